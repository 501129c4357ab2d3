"""CLIP-Nav and Seq CLIP-Nav (Dorbala et al.), in continuous space.

CLIP-Nav, per decision: score the current keyphrase on the four views (the Keyphrase
Grounding Score, KGS); the best view is the "CLIP-chosen image"; drive to the rule's
waypoint in it (:mod:`navigator.mapping.waypoints`), falling back to the next-best view
when a view has none. A chosen KGS at or above ``kgs_threshold`` moves on to the next keyphrase;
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
scenes have one level). The random walk (:mod:`navigator.policies.random_walk`) ignores
hints: it is the baseline.

Scores come from a :class:`~navigator.scorers.base.GroundingScorer`, normalised to [0, 1]
the same way for every scorer, so thresholds mean the same for CLIP and the oracle.

Continuous-space options (``continuous``, a
:class:`~navigator.policies.clip_nav_config.ContinuousConfig`; all off by default, which is
the paper's method):

- ``approach``: when the activity is grounded, drive toward its points (from depth, see
  :mod:`navigator.mapping.approach`) until within ``approach_distance`` of them, then STOP.
- ``memory``: exploration memory. The cameras' footprints mark the navmap explored
  (:mod:`navigator.mapping.coverage`); among the views whose KGS is within ``tie_margin`` of
  the best, and among each view's candidate waypoints, the one with the most unexplored
  navigable space within ``gain_radius`` wins (not only "not near a visited node";
  :mod:`navigator.mapping.memory`).
- ``confirm_landmark``: an activity with a nearness relation ("water the plant beside the
  blanket", :func:`~navigator.instructions.relations.relation_of`) counts as grounded only
  in a view where its head ("water the plant") and its landmark ("the blanket") each reach
  ``ac_threshold``; approach then drives to the head's points nearest the landmark. A
  category-level grounder otherwise stops at whichever plant it sees first.
- ``rank_ordinals``: a keyphrase with an ordinal ("walk into the second bedroom") counts
  only at the instance of that rank among those seen, ranked by geodesic distance from the
  start as the episodes count (:class:`~navigator.mapping.instances.Ordinals`, as the value
  map); a view that grounds an instance of the wrong rank scores 0 for the view choice, so the
  robot looks elsewhere instead of entering the first bedroom again.
- ``backtrack_to_anchor`` (Seq): back to where the last keyphrase was grounded once its
  SGS is lost, instead of the paper's rule (:mod:`navigator.policies.anchor`).

Per decision, after the budget check (:class:`~navigator.policies.base.InstructionPolicy`),
:meth:`ClipNav._decide` takes the first of its modes that acts: check the activity (STOP,
or start approaching it), continue an approach, continue a return, else choose a view
(and from it backtrack, or advance to the next keyphrase).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.navigator.base import NavContext
from clipnav.navigator.instructions import NavHint
from clipnav.navigator.instructions.llm import LLMConfig
from clipnav.navigator.instructions.relations import relation_of
from clipnav.navigator.mapping.approach import ApproachConfig, approach_goal, grounded_points
from clipnav.navigator.mapping.coverage import ExploredMap, footprints
from clipnav.navigator.mapping.instances import Ordinals
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.mapping.waypoints import WaypointChooser
from clipnav.navigator.policies.anchor import AnchorTrail
from clipnav.navigator.policies.base import NOT_RESET, InstructionPolicy, NavmapCache
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.clip_nav_state import (
    ClipNavState,
    Look,
    MapTools,
    Mode,
    Outcome,
    Point,
    choose_view,
    return_leg,
)
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.types import Observation

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


class ClipNav(InstructionPolicy):
    """CLIP-Nav; with ``config.sequence`` it is Seq CLIP-Nav (see the module docstring)."""

    def __init__(
        self,
        scorer: GroundingScorer,
        config: ClipNavConfig = ClipNavConfig(),
        llm: LLMConfig | None = None,
    ) -> None:
        super().__init__(scorer, config, llm)
        self.name = "seq-clip-nav" if config.sequence else "clip-nav"
        self._maps = NavmapCache(self._map_tools)
        self._state: ClipNavState | None = None

    @staticmethod
    def _needs_depth(policy: ClipNavConfig) -> bool:
        return policy.continuous.needs_depth

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name, "scorer": self.scorer.name, **self.policy.flat()}

    @property
    def state(self) -> ClipNavState:
        """This episode's state; RuntimeError before :meth:`reset`."""
        if self._state is None:
            raise RuntimeError(NOT_RESET)
        return self._state

    @property
    def _anchored(self) -> bool:
        return self.policy.sequence and self.policy.continuous.backtrack_to_anchor

    def _map_tools(self, navmap: NavMap) -> MapTools:
        c = self.policy.continuous
        plans = c.approach or self.policy.sequence or c.rank_ordinals
        return MapTools(
            WaypointChooser(navmap, self.policy.waypoints), Planner(navmap) if plans else None
        )

    def _start(self, context: NavContext) -> None:
        self._tools = self._maps.get(context.navmap)
        c = self.policy.continuous
        relation = relation_of(self.activity) if c.confirm_landmark else None
        self._state = ClipNavState(
            explored=ExploredMap(context.navmap) if c.memory else None,
            ordinals=Ordinals(self.keyphrases, c.rank_ordinals),
            relation=relation,
            # the head ("water the plant") and the landmark ("the blanket"), each at its
            # object's activity threshold (as with one ac_threshold for both)
            relation_thresholds=np.array(
                [self.policy.activity_threshold(p) for p in relation or ()]
            ),
        )

    def _decision_data(self) -> dict[str, Any]:
        return {
            "keyphrase_index": self.episode.k,
            "keyphrase": self.phrase,
            "activity": self.activity,
            "backtracks": self.state.backtracks,
            "ac_threshold": self.ac_threshold,
        }

    def _decide(self, obs: Observation, step: int, data: dict[str, Any]) -> Outcome:
        look = self._look(obs, step, data)
        return (
            self._check_activity(look)
            or self._continue_approach(look)
            or self._continue_return(look)
            or self._choose_view(look)
        )

    # ---- the modes

    def _look(self, obs: Observation, step: int, data: dict[str, Any]) -> Look:
        """Score the phrases on the views; mark what the cameras see (memory); the
        distances from the start on the first decision (ordinals)."""
        s, navmap = self.state, self.episode.navmap
        phrases = [self.phrase, self.activity]
        if s.trail is not None:
            phrases.append(s.trail.phrase)
        if s.relation is not None:
            phrases.extend(s.relation)
        scores = self.scorer.score(obs.views, phrases)  # [4 views, 2 to 5]
        ac = scores[:, 1]
        data.update(
            kgs=[float(v) for v in scores[:, 0]],
            ac_scores=[float(v) for v in ac],
            ac_score=float(ac.max()),
        )
        grounded = ac >= self.ac_threshold
        if s.relation is not None:
            both = (scores[:, -2:] >= s.relation_thresholds).all(axis=1)
            data["landmark_views"] = [CAMERA_NAMES[v] for v in np.flatnonzero(both)]
            grounded &= both
        if s.explored is not None:
            camera = self.policy.camera
            s.explored.update(footprints(obs.views.depth, obs.pose, camera, navmap, stride=4))
        if s.ordinals.of and s.start_distance is None:
            planner = self._planner
            planner.plan_from(obs.pose.xy)
            s.start_distance = planner.distance.copy()
        return Look(obs, step, data, scores, grounded)

    def _check_activity(self, look: Look) -> Outcome | None:
        """The activity grounded where it may stop the episode: STOP, or with approach
        start (or re-aim) the approach toward its points."""
        may_stop = self.episode.in_activity or not self.policy.stop_after_last_keyphrase
        if not (may_stop and look.grounded.any()):
            return None
        s, ac = self.state, look.scores[:, 1]
        view = int(np.argmax(np.where(look.grounded, ac, -np.inf)))
        look.data["chosen_view"] = CAMERA_NAMES[view]
        if not self.policy.continuous.approach:
            return look.outcome("stop", stop="activity_grounded")
        landmark = None if s.relation is None else s.relation[1]
        s.approach(
            grounded_points(
                look.obs, view, self.activity, self.scorer, self.policy.camera, 2, landmark
            )
        )
        return None

    def _continue_approach(self, look: Look) -> Outcome | None:
        """Drive toward the activity's points; STOP within reach or when no closer."""
        s = self.state
        if s.mode is not Mode.APPROACH or s.target is None:
            return None
        planner = self._planner
        planner.plan_from(look.pose.xy)
        config = ApproachConfig(distance=self.policy.continuous.approach_distance)
        goal = approach_goal(self.episode.navmap, planner.distance, s.target, look.pose.xy, config)
        wp = None if goal is None else planner.waypoint_to(goal, 2.5)
        if wp is None:
            return look.outcome("stop", stop="activity_grounded")
        return look.outcome("approach", wp)

    def _continue_return(self, look: Look) -> Outcome | None:
        """The next leg back to the node or anchor; None once there (or stuck)."""
        if self.state.mode is not Mode.RETURN:
            return None
        back = self._return_leg(look.here)
        return None if back is None else look.outcome("backtrack", back)

    def _choose_view(self, look: Look) -> Outcome:
        """The best view's waypoint (the hint's view first, ranked views with ordinals);
        from the new node Seq may backtrack, else the keyphrase may advance."""
        s, episode = self.state, self.episode
        s.visited.append(look.here)
        prefer = self._hint_view(look.data)
        kgs, counted = look.scores[:, 0], None
        if not episode.in_activity and episode.k in s.ordinals.of:
            kgs, counted = self._rank_views(look.obs, kgs, look.data)
        prefer = prefer if counted is None else counted
        chosen, wp = choose_view(
            s, self._tools.chooser, look.pose, kgs, prefer, self.policy.continuous
        )
        if wp is None:
            return look.outcome("stop", stop="no_waypoint")
        chosen_kgs = float(kgs[chosen])
        look.data["chosen_view"] = CAMERA_NAMES[chosen]
        s.nodes.append((look.here, chosen_kgs))
        s.since_advance += 1
        back = self._backtrack(look)
        if back is not None:
            s.excluded.append(wp)
            return look.outcome("backtrack", back)
        if chosen_kgs >= self.policy.kgs_threshold and counted in (None, chosen):
            self._advance(look)
        return look.outcome("waypoint", wp)

    def _backtrack(self, look: Look) -> Point | None:
        """Seq: the first leg back when the trail is lost (the anchor's, or the paper's
        SGS rule), else None."""
        s, cfg = self.state, self.policy
        if s.trail is not None:
            score = float(look.scores[:, 2].max())
            if s.trail.lost(look.here, score, cfg.sgs_window, cfg.sgs_threshold):
                leave = s.anchor_backtrack(cfg.max_backtracks, look.data)
                return None if leave is None else self._return_leg(leave)
            return None
        if cfg.sequence and not self._anchored:
            back_to = s.sgs_backtrack(cfg, look.data)
            if back_to is not None:
                # drive back along the planner's path, never straight through a wall
                s.begin_return(back_to)
                return self._return_leg(look.here)
        return None

    def _advance(self, look: Look) -> None:
        """The chosen view grounds the keyphrase: on to the next (never in the activity
        phase); with backtrack_to_anchor its node becomes the anchor."""
        if self.episode.in_activity:
            return
        s = self.state
        if self._anchored:
            s.trail = AnchorTrail(position=look.here, phrase=self.phrase)
        look.data["advanced_to"] = self.advance()
        s.since_advance = 0
        s.best_sgs = 0.0

    # ---- helpers of the modes

    @property
    def _planner(self) -> Planner:
        planner = self._tools.planner
        if planner is None:  # built whenever a mode that plans is on
            raise RuntimeError("CLIP-Nav plans only with approach, sequence or rank_ordinals")
        return planner

    def _hint_view(self, data: dict[str, Any]) -> int | None:
        """On a keyphrase's first decision with follow_hints: the view its hint names."""
        s, k = self.state, self.episode.k
        if not self.policy.follow_hints or s.hinted == k:
            return None
        prefer = preferred_view(self.breakdown.hints, k)
        s.hinted = k
        if prefer is not None:
            data["hint_view"] = CAMERA_NAMES[prefer]
        return prefer

    def _rank_views(
        self, obs: Observation, kgs: np.ndarray, data: dict[str, Any]
    ) -> tuple[np.ndarray, int | None]:
        """rank_ordinals: (KGS with the views that ground an instance of the wrong rank
        set to 0, the view whose grounding counts or None)."""
        s, cfg = self.state, self.policy
        if s.start_distance is None:  # set by the first decision's look
            raise RuntimeError("rank_ordinals needs the distances from the start")
        out = kgs.copy()
        for view in np.argsort(-kgs, kind="stable"):
            if kgs[view] < cfg.kgs_threshold:
                break
            points = grounded_points(obs, int(view), self.phrase, self.scorer, cfg.camera, 2)
            navmap = self.episode.navmap
            if s.ordinals.counts(self.episode.k, points, navmap, s.start_distance, data):
                return out, int(view)
            out[view] = 0.0
        data["wrong_rank_views"] = [CAMERA_NAMES[v] for v in np.flatnonzero(out < kgs)]
        return out, None

    def _return_leg(self, here: Point) -> Point | None:
        return return_leg(self.state, self._planner, self.episode.navmap, here)


_HINT_VIEWS = {"left": "left", "right": "right", "around": "back", "ahead": "front"}


def preferred_view(hints: tuple[NavHint, ...], keyphrase_index: int) -> int | None:
    """The camera (index into ``CAMERA_NAMES``) that the hints of keyphrase
    ``keyphrase_index`` name: its first turn ("left", "right", "around" -> "back"), else a
    straight hint ("front"); None without either."""
    mine = [h for h in hints if h.keyphrase_index == keyphrase_index]
    turns = [h for h in mine if h.kind == "turn"] or [h for h in mine if h.kind == "straight"]
    return CAMERA_NAMES.index(_HINT_VIEWS[turns[0].value]) if turns else None
