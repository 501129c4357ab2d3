"""The policies: random walk, CLIP-Nav and Seq CLIP-Nav (Dorbala et al.), in continuous space.

CLIP-Nav, per decision: score the current keyphrase on the four views (the Keyphrase
Grounding Score, KGS); the best view is the "CLIP-chosen image"; drive to the rule's
waypoint in it (:mod:`navigator.waypoints`), falling back to the next-best view when a
view has none. A chosen KGS at or above ``kgs_threshold`` moves on to the next keyphrase;
after the last one is grounded the agent is in the activity phase: the Activity Component
(AC) guides the view choice and its best score at or above ``ac_threshold`` stops the
episode (``stop_after_last_keyphrase=False`` lets the AC stop it at any time); the step
budget stops it otherwise.

Seq CLIP-Nav adds backtracking: the Sequence Grounding Score (SGS) is the mean KGS of the
chosen images over the last ``sgs_window`` nodes of the current keyphrase. When the SGS
falls below ``sgs_threshold`` after having reached it (the trail was found, then lost),
the agent drives back ``backtrack_nodes`` nodes, along the navmap path in straight legs
(never straight through a wall), and excludes the abandoned branch from later choices.
(Backtracking while nothing has been grounded yet would only undo exploration.)

Hints (:class:`~navigator.instructions.NavHint`, the directions the breakdown takes out of
the keyphrases): with ``follow_hints``, on the first decision of a keyphrase CLIP-Nav tries
the view a turn or straight hint of that keyphrase names first (:func:`preferred_view`);
without an AC, the stop landmark of the last stop hint is the phrase that stops the episode
(:attr:`~navigator.instructions.Breakdown.stop_phrase`). Level hints are not used (the
scenes have one level). The random walk ignores hints: it is the baseline.

Scores come from a :class:`~navigator.scorers.base.GroundingScorer`, normalised to [0, 1]
the same way for every scorer, so thresholds mean the same for CLIP and the oracle.

Continuous-space options (all off by default, which is the paper's method):

- ``approach``: when the activity is grounded, drive toward its points (from depth, see
  :mod:`navigator.approach`) until within ``approach_distance`` of them, then STOP.
- ``memory``: exploration memory. The cameras' footprints mark the navmap explored
  (:mod:`navigator.coverage`); among the views whose KGS is within ``tie_margin`` of the
  best, and among each view's candidate waypoints, the one with the most unexplored
  navigable space within ``gain_radius`` wins (not only "not near a visited node";
  :mod:`navigator.memory`).
- ``confirm_landmark``: an activity with a nearness relation ("water the plant beside the
  blanket", :func:`~navigator.approach.relation_of`) counts as grounded only in a view where
  its head ("water the plant") and its landmark ("the blanket") each reach
  ``ac_threshold``; approach then drives to the head's points nearest the landmark. A
  category-level grounder otherwise stops at whichever plant it sees first.
- ``rank_ordinals``: a keyphrase with an ordinal ("walk into the second bedroom") counts
  only at the instance of that rank among those seen, ranked by geodesic distance from the
  start as the episodes count (:class:`~navigator.instances.Ordinals`, as the value map);
  a view that grounds an instance of the wrong rank scores 0 for the view choice, so the
  robot looks elsewhere instead of entering the first bedroom again.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np
from clipnav.navigator.anchor import AnchorTrail
from clipnav.navigator.approach import ApproachConfig, approach_goal, grounded_points, relation_of
from clipnav.navigator.base import Action, Decision, NavContext, decision
from clipnav.navigator.clip_nav_config import PAPER_AC_THRESHOLD
from clipnav.navigator.clip_nav_config import ClipNavConfig as ClipNavConfig  # re-exported
from clipnav.navigator.coverage import ExploredMap, footprints
from clipnav.navigator.instances import Ordinals
from clipnav.navigator.instructions import NavHint, break_down
from clipnav.navigator.llm import LLMConfig
from clipnav.navigator.memory import most_unexplored
from clipnav.navigator.planning import Planner
from clipnav.navigator.random_walk import RandomWalk as RandomWalk  # re-exported: navigator.spec
from clipnav.navigator.random_walk import RandomWalkConfig as RandomWalkConfig
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.navigator.verify import Verifier, candidate_points
from clipnav.navigator.waypoints import WaypointChooser
from clipnav.sim.env import STOP, Observation, Waypoint
from clipnav.sim.robot import CAMERA_NAMES


class ClipNav:
    """CLIP-Nav; with ``config.sequence`` it is Seq CLIP-Nav."""

    def __init__(
        self,
        scorer: GroundingScorer,
        config: ClipNavConfig = ClipNavConfig(),
        llm: LLMConfig | None = None,
    ) -> None:
        self.scorer = scorer
        self.config = config.with_ac_default(PAPER_AC_THRESHOLD)
        self.llm = llm
        self.name = "seq-clip-nav" if config.sequence else "clip-nav"
        self._chooser: WaypointChooser | None = None
        self._planner: Planner | None = None
        self._navmap_id: int | None = None

    @property
    def needs_segmentation(self) -> bool:
        return self.scorer.needs_segmentation

    @property
    def _anchored(self) -> bool:
        return self.config.sequence and self.config.backtrack_to_anchor

    @property
    def needs_depth(self) -> bool:
        return self.config.approach or self.config.memory or self.config.rank_ordinals

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name, "scorer": self.scorer.name, **asdict(self.config)}

    def reset(self, instruction: str, context: NavContext) -> None:
        if self._chooser is None or self._navmap_id != id(context.navmap):
            self._chooser = WaypointChooser(context.navmap, self.config.waypoints)
            needs_planner = (
                self.config.approach or self.config.sequence or self.config.rank_ordinals
            )
            self._planner = Planner(context.navmap) if needs_planner else None
            self._navmap_id = id(context.navmap)
        self.navmap = context.navmap
        self.explored = ExploredMap(context.navmap) if self.config.memory else None
        self.target: np.ndarray | None = None  # approach: (N, 2) points of the activity
        self.verifier = Verifier() if self.config.verify else None
        self.trail: AnchorTrail | None = None  # backtrack_to_anchor: since the last advance
        self.returning: tuple[float, float] | None = None  # driving back to this node or anchor
        begin_episode = getattr(self.scorer, "begin_episode", None)
        if callable(begin_episode):  # scorers with per-episode caches (CLIP's images)
            begin_episode()
        bd = break_down(
            instruction,
            method=self.config.breakdown,
            max_words=self.config.max_words,
            llm=self.llm,
        )
        self.breakdown = bd
        self.keyphrases: list[str] = list(bd.keyphrases) or [bd.nc]
        self.activity: str = bd.stop_phrase
        self.ordinals = Ordinals(self.keyphrases, self.config.rank_ordinals)
        self._start_distance: np.ndarray | None = None
        self.relation = relation_of(self.activity) if self.config.confirm_landmark else None
        self.ac_threshold = self.config.activity_threshold(self.activity)
        # confirm_landmark: the head ("water the plant") and the landmark ("the blanket"),
        # each at its object's activity threshold (as with one ac_threshold for both)
        self.relation_thresholds = np.array(
            [self.config.activity_threshold(p) for p in self.relation or ()]
        )
        self.hinted = -1  # the last keyphrase whose hint view was tried
        self.k = 0  # == len(keyphrases): every keyphrase grounded, the activity phase
        self.step = 0
        self.nodes: list[tuple[tuple[float, float], float]] = []  # (position, chosen KGS)
        self.since_advance = 0  # nodes since the keyphrase last changed
        self.best_sgs = 0.0
        self.visited: list[tuple[float, float]] = []
        self.excluded: list[tuple[float, float]] = []
        self.backtracks = 0

    @property
    def phrase(self) -> str:
        """The phrase that guides the view choice now: a keyphrase, then the activity."""
        return self.keyphrases[self.k] if self.k < len(self.keyphrases) else self.activity

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        if self._chooser is None:
            raise RuntimeError("call reset() before act()")
        cfg = self.config
        pose = obs.pose
        here = (pose.x, pose.y)
        step = self.step
        self.step += 1
        in_activity = self.k >= len(self.keyphrases)
        data: dict[str, Any] = {
            "keyphrase_index": self.k,
            "keyphrase": self.phrase,
            "activity": self.activity,
            "backtracks": self.backtracks,
            "ac_threshold": self.ac_threshold,
        }
        if step >= cfg.max_steps:
            return STOP, decision(step, "stop", pose, stop_reason="budget", data=data)
        phrases = [self.phrase, self.activity]
        if self.trail is not None:
            phrases.append(self.trail.phrase)
        if self.relation is not None:
            phrases.extend(self.relation)
        scores = self.scorer.score(obs.views, phrases)  # [4 views, 2 to 5]
        kgs, ac = scores[:, 0], scores[:, 1]
        data.update(
            kgs=[float(v) for v in kgs],
            ac_scores=[float(v) for v in ac],
            ac_score=float(ac.max()),
        )
        grounded = ac >= self.ac_threshold
        if self.relation is not None:
            both = (scores[:, -2:] >= self.relation_thresholds).all(axis=1)
            data["landmark_views"] = [CAMERA_NAMES[v] for v in np.flatnonzero(both)]
            grounded &= both
        if self.explored is not None:
            self.explored.update(
                footprints(obs.views.depth, pose, cfg.camera, self.navmap, stride=4)
            )
        if self.ordinals.of and self._start_distance is None:
            assert self._planner is not None
            self._planner.plan_from(pose.xy)
            self._start_distance = self._planner.distance.copy()
        if (in_activity or not cfg.stop_after_last_keyphrase) and grounded.any():
            view = int(np.argmax(np.where(grounded, ac, -np.inf)))
            data["chosen_view"] = CAMERA_NAMES[view]
            if not cfg.approach:
                return STOP, decision(
                    step, "stop", pose, stop_reason="activity_grounded", data=data
                )
            landmark = None if self.relation is None else self.relation[1]
            if self.verifier is None:
                self.target = grounded_points(
                    obs, view, self.activity, self.scorer, cfg.camera, stride=2, landmark=landmark
                )
            else:  # a candidate, verified on arrival (navigator/verify.py)
                self.target = self.verifier.take(
                    candidate_points(obs, view, self.activity, self.scorer, cfg.camera, 2, landmark)
                )
        if self.target is not None:
            if self.verifier is not None:
                data.update(self.verifier.observe(obs, ac, self.activity, self.scorer, cfg.camera))
            out = self._approach(step, pose, data)
            if out is not None:
                return out
        if self.returning is not None:
            back = self._return_step(pose)
            if back is not None:
                return Waypoint(*back), decision(step, "backtrack", pose, waypoint=back, data=data)
        self.visited.append(here)
        prefer = None
        if cfg.follow_hints and self.hinted != self.k:
            prefer = preferred_view(self.breakdown.hints, self.k)
            self.hinted = self.k
            if prefer is not None:
                data["hint_view"] = CAMERA_NAMES[prefer]
        counted = None
        if not in_activity and self.k in self.ordinals.of:
            kgs, counted = self._rank_views(obs, kgs, data)
        chosen, wp = self._choose(pose, kgs, prefer if counted is None else counted)
        if wp is None:
            return STOP, decision(step, "stop", pose, stop_reason="no_waypoint", data=data)
        chosen_kgs = float(kgs[chosen])
        data["chosen_view"] = CAMERA_NAMES[chosen]
        self.nodes.append((here, chosen_kgs))
        self.since_advance += 1
        if self.trail is not None:
            if self.trail.lost(here, float(scores[:, 2].max()), cfg.sgs_window, cfg.sgs_threshold):
                back = self._start_return(data)
                if back is not None:
                    self.excluded.append(wp)
                    return Waypoint(*back), decision(
                        step, "backtrack", pose, waypoint=back, data=data
                    )
        elif cfg.sequence and not self._anchored:
            back_to = self._sequence_check(data)
            if back_to is not None:
                # drive back along the planner's path, never straight through a wall
                self.returning = back_to
                back = self._return_step_from(here)
                if back is not None:
                    self.excluded.append(wp)
                    return Waypoint(*back), decision(
                        step, "backtrack", pose, waypoint=back, data=data
                    )
        if not in_activity and chosen_kgs >= cfg.kgs_threshold and counted in (None, chosen):
            if self._anchored:
                self.trail = AnchorTrail(position=here, phrase=self.phrase)
            self.k += 1
            self.since_advance = 0
            self.best_sgs = 0.0
            data["advanced_to"] = self.k
        return Waypoint(*wp), decision(step, "waypoint", pose, waypoint=wp, data=data)

    def _rank_views(
        self, obs: Observation, kgs: np.ndarray, data: dict[str, Any]
    ) -> tuple[np.ndarray, int | None]:
        """rank_ordinals: (KGS with the views that ground an instance of the wrong rank
        set to 0, the view whose grounding counts or None)."""
        assert self._start_distance is not None
        cfg = self.config
        out = kgs.copy()
        for view in np.argsort(-kgs, kind="stable"):
            if kgs[view] < cfg.kgs_threshold:
                break
            points = grounded_points(obs, int(view), self.phrase, self.scorer, cfg.camera, 2)
            if self.ordinals.counts(self.k, points, self.navmap, self._start_distance, data):
                return out, int(view)
            out[view] = 0.0
        data["wrong_rank_views"] = [CAMERA_NAMES[v] for v in np.flatnonzero(out < kgs)]
        return out, None

    def _start_return(self, data: dict[str, Any]) -> tuple[float, float] | None:
        """backtrack_to_anchor: exclude the trail, head back to its anchor."""
        assert self.trail is not None
        if self.backtracks >= self.config.max_backtracks:
            return None
        self.excluded.extend(self.trail.nodes[1:])  # the anchor itself stays allowed
        self.trail.nodes.clear()
        self.backtracks += 1
        data["backtracks"] = self.backtracks
        self.returning = self.trail.position
        return self._return_step_from(self.nodes[-1][0])

    def _return_step(self, pose: Any) -> tuple[float, float] | None:
        return self._return_step_from((pose.x, pose.y))

    def _return_step_from(self, here: tuple[float, float]) -> tuple[float, float] | None:
        """The next straight segment of the planner's path back to ``self.returning`` (the
        anchor, or the node Seq CLIP-Nav backtracks to); None (and the return ends) when
        the robot is there or the path cannot be driven."""
        assert self._planner is not None and self.returning is not None
        goal = np.asarray(self.returning)
        if float(np.linalg.norm(goal - np.asarray(here))) < 0.3:
            self.returning = None
            return None
        self._planner.plan_from(np.asarray(here))
        cell = self.navmap.world_to_cell(self.navmap.nearest_free(goal))
        wp = self._planner.waypoint_to((int(cell[0]), int(cell[1])), 2.5)
        if wp is None:
            self.returning = None
        return wp

    def _approach(
        self, step: int, pose: Any, data: dict[str, Any]
    ) -> tuple[Action, Decision] | None:
        """Drive toward the activity's points; STOP within reach or when no closer (with
        verify, only when the evidence passes stop_threshold; else None: look on)."""
        assert self._planner is not None and self.target is not None
        self._planner.plan_from(pose.xy)
        config = ApproachConfig(distance=self.config.approach_distance)
        goal = approach_goal(self.navmap, self._planner.distance, self.target, pose.xy, config)
        wp = None if goal is None else self._planner.waypoint_to(goal, 2.5)
        if wp is None:
            v = self.verifier
            if v is not None and v.evidence.value < self.config.stop_threshold:
                v.reject()
                self.target = None
                data["rejected_target"] = True
                return None
            return STOP, decision(step, "stop", pose, stop_reason="activity_grounded", data=data)
        return Waypoint(*wp), decision(step, "approach", pose, waypoint=wp, data=data)

    def _choose(
        self, pose: Any, kgs: np.ndarray, prefer: int | None = None
    ) -> tuple[int, tuple[float, float] | None]:
        """Best-scoring view that has a waypoint (the ``prefer`` view first), avoiding
        visited and excluded nodes; when no view has one, allow visited nodes, then
        anything, then nearer waypoints (never a dead stop while the map has a way out).
        With memory and no
        preferred view, the most unexplored space among near-ties."""
        assert self._chooser is not None
        order = [int(v) for v in np.argsort(-kgs, kind="stable")]
        if prefer is not None:
            order = [prefer] + [v for v in order if v != prefer]
        elif self.explored is not None:
            found = most_unexplored(
                self._chooser,
                self.explored,
                pose,
                kgs,
                order,
                self.visited + self.excluded,
                gain_radius=self.config.gain_radius,
                tie_margin=self.config.tie_margin,
            )
            if found[1] is not None:
                return found
        for avoid in (self.visited + self.excluded, self.excluded, []):
            for view in order:
                wp = self._chooser.best(pose, view, avoid=avoid)
                if wp is not None:
                    return view, wp
        return self._chooser.way_out(pose, order) or (-1, None)

    def _sequence_check(self, data: dict[str, Any]) -> tuple[float, float] | None:
        """Seq CLIP-Nav: SGS over the last n nodes of the current keyphrase. Backtrack k
        nodes when it falls below the threshold after having reached it (the trail was
        found and then lost), excluding the abandoned branch; else None."""
        cfg = self.config
        n = min(cfg.sgs_window, self.since_advance)
        sgs = float(np.mean([s for _, s in self.nodes[-n:]]))
        data["sgs"] = sgs
        if n < cfg.sgs_window:
            return None
        if sgs >= cfg.sgs_threshold:
            self.best_sgs = max(self.best_sgs, sgs)
            return None
        if (
            self.best_sgs < cfg.sgs_threshold
            or len(self.nodes) <= cfg.backtrack_nodes
            or self.backtracks >= cfg.max_backtracks
        ):
            return None
        back_to = self.nodes[-1 - cfg.backtrack_nodes][0]
        self.excluded.extend(p for p, _ in self.nodes[-cfg.backtrack_nodes :])
        del self.nodes[-(cfg.backtrack_nodes + 1) :]  # back_to is added again on arrival
        self.since_advance = max(0, self.since_advance - cfg.backtrack_nodes - 1)
        self.backtracks += 1
        self.best_sgs = 0.0
        data["backtracks"] = self.backtracks
        return back_to


_HINT_VIEWS = {"left": "left", "right": "right", "around": "back", "ahead": "front"}


def preferred_view(hints: tuple[NavHint, ...], keyphrase_index: int) -> int | None:
    """The camera (index into ``CAMERA_NAMES``) that the hints of keyphrase
    ``keyphrase_index`` name: its first turn ("left", "right", "around" -> "back"), else a
    straight hint ("front"); None without either."""
    mine = [h for h in hints if h.keyphrase_index == keyphrase_index]
    turns = [h for h in mine if h.kind == "turn"] or [h for h in mine if h.kind == "straight"]
    return CAMERA_NAMES.index(_HINT_VIEWS[turns[0].value]) if turns else None
