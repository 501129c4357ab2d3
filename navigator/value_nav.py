"""Value-map navigator: VLFM-style frontier exploration guided by grounding scores.

Per decision (thresholds, budget, breakdown and approach distance come from the
:class:`~navigator.policies.ClipNavConfig` it is given): score every phrase of the
instruction (keyphrases and activity) on the four views with any
:class:`~navigator.scorers.base.GroundingScorer`; project the scores onto the navmap
cells each view shows (:mod:`navigator.value_map`) and mark those cells explored
(:mod:`navigator.coverage`). Keyphrases advance and the activity stops the episode with
CLIP-Nav's thresholds (:mod:`navigator.policies`), the stop preceded by an approach
toward the grounded points (:mod:`navigator.approach`); a target that is no longer
grounded on arrival is dropped, and one where the last keyphrase (the room) was not
grounded near it or near the robot is ignored (``context_gate``). A keyphrase with an
ordinal ("the second bedroom") counts only at the instance of that rank by distance from
the start (:mod:`navigator.instances`, ``count_ordinals``): until it is seen, the other
instances' values are masked out of the guide, and afterwards out of the context gate.
Otherwise the robot heads for the frontier (:mod:`navigator.frontiers`) of highest utility

    u(f) = V(f) + context_weight * max_{earlier keyphrases} V'(f)
           + gain_weight * min(A(f), max_gain) - distance_weight * d(f)

with ``V(f)`` the current phrase's best value within ``value_radius`` of the frontier
cell, ``A(f)`` its opening (unexplored navigable square metres behind it) and ``d(f)``
its path cost (metres, longer near walls), one straight line-of-sight segment of at most
``step`` metres per decision (:mod:`navigator.planning`), aimed up to ``overshoot``
metres past the frontier into the unseen space behind it. Earlier keyphrases (usually the
room) keep pulling toward where they were seen while the object is searched. With no
frontier left the robot goes to the best-valued cell it has not stood near.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from clipnav.navigator.approach import (
    ApproachConfig,
    approach_goal,
    grounded_points,
    grounded_points_3d,
)
from clipnav.navigator.base import Action, Decision, NavContext, NavigatorMaps, decision
from clipnav.navigator.coverage import ExploredMap, Footprint, footprints
from clipnav.navigator.frontiers import Frontier, beyond_frontier, frontier_clusters
from clipnav.navigator.instances import Ordinals
from clipnav.navigator.instructions import break_down
from clipnav.navigator.llm import LLMConfig
from clipnav.navigator.planning import Planner
from clipnav.navigator.policies import ClipNavConfig
from clipnav.navigator.rooms import RoomConfig, RoomEvidence, view_evidence
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.navigator.value_map import ValueMap
from clipnav.navigator.verify import Verifier, VerifyConfig, localize
from clipnav.sim.env import STOP, Observation, Waypoint
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NavMap
from clipnav.sim.robot import CAMERA_NAMES
from scipy import ndimage

VALUE_MAP_AC_THRESHOLD = 0.1
"""The value map's activity threshold when none is given (best on the development
apartments with the semantic oracle: docs/NAVIGATION.md)."""


@dataclass(frozen=True)
class ValueMapConfig:
    """What the value-map navigator adds to CLIP-Nav's thresholds, budget and breakdown
    (those come from its :class:`~navigator.policies.ClipNavConfig`)."""

    step: float = 2.5
    """value-map: longest waypoint, metres"""
    distance_weight: float = 0.02
    """value-map: frontier utility lost per metre of path"""
    gain_weight: float = 0.005
    """value-map: frontier utility per square metre of unexplored space behind it"""
    max_gain: float = 40.0
    """value-map: unexplored square metres counted at most per frontier"""
    context_weight: float = 0.5
    """value-map: weight of earlier keyphrases' values while a later one guides"""
    context_gate: float = 0.3
    """value-map: a target counts only where the last keyphrase's value near it or near
    the robot (context_radius) reaches this (0: off; tells instances in other rooms apart)"""
    overshoot: float = 0.0
    """value-map: metres to drive past the chosen frontier into unseen space (default 0:
    to the frontier)"""
    context_radius: float = 1.0
    """value-map: metres around the target's points and the robot that context_gate reads"""
    retarget_radius: float = 1.5
    """value-map: while approaching, a new grounding replaces the target only within this
    many metres of it"""
    confirm_ratio: float = 0.9
    """value-map: on arrival the target is confirmed at this fraction of --ac-threshold
    (detect strictly, confirm a little looser; 1: as strict)"""
    count_ordinals: bool = True
    """value-map: ignore ordinals (by default "the second bedroom" counts only at the bedroom
    second nearest the start among those seen)"""
    confirm: Literal["fused", "frame"] = "fused"
    """value-map: on arrival stop when the target's evidence fused over views, crops and
    decisions reaches --stop-threshold (fused, navigator/verify.py), or when one frame's
    best activity score reaches --confirm-ratio of --ac-threshold (frame)"""
    never_stop: bool = False
    """value-map: verify every target and never stop at one (for `clipnav stop-calibrate`)"""
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    rooms: RoomConfig = field(default_factory=RoomConfig)
    value_radius: float = 0.3
    min_frontier: int = 8
    visited_radius: float = 1.0
    stride: int = 4

    def __post_init__(self) -> None:
        if not 0.0 < self.confirm_ratio <= 1.0:
            raise ConfigError(f"confirm_ratio must be in (0, 1], got {self.confirm_ratio}")
        if not 0.0 <= self.context_gate <= 1.0:
            raise ConfigError(f"context_gate must be in [0, 1], got {self.context_gate}")
        if self.confirm not in ("fused", "frame"):
            raise ConfigError(f"confirm must be 'fused' or 'frame', got {self.confirm!r}")
        if self.min_frontier < 1 or self.stride < 1:
            raise ConfigError(
                f"min_frontier and stride must be >= 1, got {self.min_frontier}, {self.stride}"
            )
        for name in ("step", "value_radius", "max_gain", "context_radius", "retarget_radius"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "distance_weight",
            "gain_weight",
            "context_weight",
            "visited_radius",
            "overshoot",
        ):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")


class ValueMapNavigator:
    """See the module docstring; needs depth (and what its scorer needs)."""

    name = "value-map"
    needs_depth = True

    def __init__(
        self,
        scorer: GroundingScorer,
        policy: ClipNavConfig = ClipNavConfig(),  # noqa: B008 - frozen, so safe to share
        config: ValueMapConfig = ValueMapConfig(),
        llm: LLMConfig | None = None,
    ) -> None:
        self.scorer = scorer
        self.policy = policy.with_ac_default(VALUE_MAP_AC_THRESHOLD)
        self.config = config
        self.llm = llm
        self.approach = ApproachConfig(distance=policy.approach_distance)
        self._planner: Planner | None = None
        self._navmap_id: int | None = None

    @property
    def needs_segmentation(self) -> bool:
        return self.scorer.needs_segmentation

    def config_dict(self) -> dict[str, Any]:
        return {
            "navigator": self.name,
            "scorer": self.scorer.name,
            "policy": asdict(self.policy),
            **asdict(self.config),
        }

    def reset(self, instruction: str, context: NavContext) -> None:
        navmap = context.navmap
        if self._planner is None or self._navmap_id != id(navmap):
            self._planner = Planner(navmap)
            self._navmap_id = id(navmap)
        begin_episode = getattr(self.scorer, "begin_episode", None)
        if callable(begin_episode):
            begin_episode()
        bd = break_down(
            instruction, method=self.policy.breakdown, max_words=self.policy.max_words, llm=self.llm
        )
        self.keyphrases: list[str] = list(bd.keyphrases) or [bd.nc]
        self.activity: str = bd.stop_phrase
        self.ac_threshold = self.policy.activity_threshold(self.activity)
        self.phrases = list(dict.fromkeys([*self.keyphrases, self.activity]))
        self.navmap: NavMap = navmap
        self.explored = ExploredMap(navmap)
        self.values = ValueMap(navmap.shape, self.phrases)
        self.k = 0
        self.step = 0
        self._start_distance: np.ndarray | None = None
        self.visited: list[tuple[float, float]] = []
        self.target: np.ndarray | None = None  # (N, 2) points being approached
        self.rejected: list[np.ndarray] = []  # centres of looked-at, not confirmed targets
        self.frontiers: list[tuple[Frontier, float]] = []  # with utility, for traces
        self.ordinals = Ordinals(self.keyphrases, self.config.count_ordinals)
        self.verifier = Verifier(self.config.verify)
        self.rooms = RoomEvidence(self.config.rooms)

    @property
    def phrase(self) -> str:
        return self.keyphrases[self.k] if self.k < len(self.keyphrases) else self.activity

    def guide(self) -> np.ndarray:
        """(H, W) the value that guides exploration now (see the module docstring)."""
        value = self.values.of(self.phrase) * self.ordinals.mask(self.k)
        if self.k and self.config.context_weight > 0:
            context = np.max(
                [
                    self.values.of(p) * self.ordinals.mask(i)
                    for i, p in enumerate(self.keyphrases[: self.k])
                ],
                axis=0,
            )
            value += self.config.context_weight * context
        return value

    def _room_evidence(
        self, kgs: np.ndarray, prints: list[Footprint], data: dict[str, Any]
    ) -> np.ndarray:
        """(n_views,) the current keyphrase's evidence per view: fused over the cells each
        view shows (navigator/rooms.py), else this frame's scores ``kgs``."""
        if not self.config.rooms.fuse_rooms:
            return kgs
        value = self.values.of(self.phrase) * self.ordinals.mask(self.k)
        room = view_evidence(value, prints)
        data["room_evidence"] = [float(v) for v in room]
        return room

    def _counts_here(self, obs: Observation, kgs: np.ndarray, data: dict[str, Any]) -> bool:
        """Whether the current keyphrase's grounding counts (:class:`Ordinals`)."""
        if self.k not in self.ordinals.of:
            return True
        assert self._start_distance is not None
        view = int(np.argmax(kgs))
        cam, stride = self.policy.camera, self.approach.stride
        points = grounded_points(obs, view, self.phrase, self.scorer, cam, stride)
        return self.ordinals.counts(self.k, points, self.navmap, self._start_distance, data)

    def maps(self) -> NavigatorMaps:
        """The guiding value map, the explored cells and the last decision's frontiers."""
        cells = np.array([f.cell for f, _ in self.frontiers], dtype=np.int64).reshape(-1, 2)
        return NavigatorMaps(
            value=np.clip(self.guide(), 0.0, 1.0),
            explored=self.explored.seen.copy(),
            frontiers=self.navmap.cell_to_world(cells).reshape(-1, 2),
            utilities=np.array([u for _, u in self.frontiers], dtype=np.float64),
        )

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        if self._planner is None:
            raise RuntimeError("call reset() before act()")
        cfg, policy = self.config, self.policy
        pose = obs.pose
        step = self.step
        self.step += 1
        data: dict[str, Any] = {
            "keyphrase_index": self.k,
            "keyphrase": self.phrase,
            "ac_threshold": self.ac_threshold,
        }
        if step >= policy.max_steps:
            return STOP, decision(step, "stop", pose, stop_reason="budget", data=data)
        scores = self.scorer.score(obs.views, self.phrases)  # [4 views, n_phrases]
        prints = footprints(obs.views.depth, pose, policy.camera, self.navmap, cfg.stride)
        self.explored.update(prints)
        self.values.update(prints, scores)
        self._planner.plan_from(pose.xy)
        if step == 0:
            self._start_distance = self._planner.distance.copy()
        self.visited.append((pose.x, pose.y))
        kgs = scores[:, self.values.index(self.phrase)]
        ac = scores[:, self.values.index(self.activity)]
        in_activity = self.k >= len(self.keyphrases)
        data.update(
            kgs=[float(v) for v in kgs], ac_scores=[float(v) for v in ac], ac_score=float(ac.max())
        )
        may_stop = in_activity or not policy.stop_after_last_keyphrase
        if may_stop and ac.max() >= self.ac_threshold:
            view = int(np.argmax(ac))
            points3 = self._candidate(obs, view)
            points = points3[:, :2]
            if (
                len(points)
                and not self._was_rejected(points)
                and self._same_target(points)
                and self._in_context(points, pose.xy, data)
            ):
                data["chosen_view"] = CAMERA_NAMES[view]
                self.target = points
                self.verifier.hold(points3)
        if self.target is not None:
            action = self._approach(pose, data, self._confirmed(obs, ac, data))
            if action is not None:
                return action
        if not in_activity:
            room = self._room_evidence(kgs, prints, data)
            if self.rooms.observe(float(room.max()), policy.kgs_threshold) and (
                self._counts_here(obs, room, data)
            ):
                self.k += 1
                self.rooms.reset()
                data["advanced_to"] = self.k
        wp = self._explore(pose, data)
        if wp is None:
            return STOP, decision(step, "stop", pose, stop_reason="no_waypoint", data=data)
        return Waypoint(*wp), decision(step, "waypoint", pose, waypoint=wp, data=data)

    def _candidate(self, obs: Observation, view: int) -> np.ndarray:
        """(N, 3) points of the activity in ``view``: with fused confirmation the crop
        that grounds it best (navigator/verify.py), else the view's centre third."""
        cam, stride = self.policy.camera, self.approach.stride
        if self.config.confirm == "fused":
            return localize(obs, view, self.activity, self.scorer, cam, stride)
        return grounded_points_3d(obs, view, self.activity, self.scorer, cam, stride)

    def _confirmed(self, obs: Observation, ac: np.ndarray, data: dict[str, Any]) -> bool:
        """Whether the target, reached now, is the activity's (see ``confirm``)."""
        if self.config.confirm == "frame":
            return bool(ac.max() >= self.config.confirm_ratio * self.ac_threshold)
        data.update(self.verifier.observe(obs, ac, self.activity, self.scorer, self.policy.camera))
        ok = self.verifier.evidence.value >= self.policy.stop_threshold
        return ok and not self.config.never_stop

    def _in_context(self, points: np.ndarray, here: np.ndarray, data: dict[str, Any]) -> bool:
        """Whether the last keyphrase was grounded near ``points`` or near the robot
        (``here``, metres; see context_gate)."""
        if self.config.context_gate <= 0 or self.keyphrases[-1] == self.activity:
            return True
        points = np.vstack([points, here[None, :]])
        r = max(1, int(round(self.config.context_radius / self.navmap.resolution)))
        last = len(self.keyphrases) - 1
        value = self.values.of(self.keyphrases[last]) * self.ordinals.mask(last)
        near = ndimage.maximum_filter(value, size=2 * r + 1)
        rc = self.navmap.world_to_cell(points)
        h, w = self.navmap.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        context = float(near[rc[ok, 0], rc[ok, 1]].max(initial=0.0))
        data["target_context"] = context
        return context >= self.config.context_gate

    def _same_target(self, points: np.ndarray) -> bool:
        """Whether ``points`` may replace the target being approached: there is none, or
        they lie within ``retarget_radius`` of it (the same thing seen again, not another
        view's grounding pulling the robot elsewhere)."""
        if self.target is None:
            return True
        apart = float(np.linalg.norm(points.mean(axis=0) - self.target.mean(axis=0)))
        return apart <= self.config.retarget_radius

    def _was_rejected(self, points: np.ndarray) -> bool:
        centre = points.mean(axis=0)
        return any(np.linalg.norm(centre - r) < 1.0 for r in self.rejected)

    def _approach(
        self, pose: Pose2D, data: dict[str, Any], confirmed: bool
    ) -> tuple[Action, Decision] | None:
        """The next approach action; None when the target, looked at from close by, is
        not confirmed (it is rejected and exploration goes on)."""
        assert self._planner is not None and self.target is not None
        goal = approach_goal(
            self.navmap, self._planner.distance, self.target, pose.xy, self.approach
        )
        wp = None if goal is None else self._planner.waypoint_to(goal, self.config.step)
        if goal is None or wp is None:
            if not confirmed:
                self.rejected.append(self.target.mean(axis=0))
                self.target = None
                self.verifier.drop()
                data["rejected_target"] = True
                return None
            return STOP, decision(
                self.step - 1, "stop", pose, stop_reason="activity_grounded", data=data
            )
        data["approach_goal"] = [float(v) for v in self.navmap.cell_to_world(goal)]
        return Waypoint(*wp), decision(self.step - 1, "approach", pose, waypoint=wp, data=data)

    def _explore(self, pose: Pose2D, data: dict[str, Any]) -> tuple[float, float] | None:
        """Waypoint toward the best frontier, else toward the best unvisited value."""
        assert self._planner is not None
        cfg = self.config
        dist = self._planner.distance
        guide = self.guide()
        r = max(1, int(round(cfg.value_radius / self.navmap.resolution)))
        local = ndimage.maximum_filter(guide, size=2 * r + 1)
        clusters = frontier_clusters(self.explored.seen, self.navmap.navigable, cfg.min_frontier)
        cell_area = self.navmap.resolution**2
        ranked = sorted(
            (
                (
                    float(local[f.cell])
                    + cfg.gain_weight * min(cfg.max_gain, f.opening * cell_area)
                    - cfg.distance_weight * float(dist[f.cell]),
                    f,
                )
                for f in clusters
                if np.isfinite(dist[f.cell])
            ),
            key=lambda t: (-t[0], t[1].cell),
        )
        self.frontiers = [(f, u) for u, f in ranked]
        data["frontiers"] = len(ranked)
        for utility, f in ranked:
            wp = None
            beyond = beyond_frontier(
                self.navmap, self.explored.seen, dist, f.cell, pose.xy, cfg.overshoot
            )
            if beyond is not None:
                wp = self._planner.waypoint_to(beyond, cfg.step)
            if wp is None:
                wp = self._planner.waypoint_to(f.cell, cfg.step)
            if wp is not None:
                data["goal"] = [float(v) for v in self.navmap.cell_to_world(f.cell)]
                data["goal_utility"] = utility
                return wp
        return self._best_unvisited(guide, data)

    def _best_unvisited(
        self, guide: np.ndarray, data: dict[str, Any]
    ) -> tuple[float, float] | None:
        assert self._planner is not None
        cfg = self.config
        ok = np.isfinite(self._planner.distance) & self.navmap.navigable
        if self.visited:
            cells = self.navmap.world_to_cell(np.asarray(self.visited))
            stood = np.zeros(self.navmap.shape, dtype=bool)
            stood[cells[:, 0], cells[:, 1]] = True
            near = ndimage.distance_transform_edt(~stood) * self.navmap.resolution
            ok &= near > cfg.visited_radius
        if not ok.any():
            return None
        cost = np.where(ok, guide - cfg.distance_weight * self._planner.distance, -np.inf)
        cell = np.unravel_index(int(np.argmax(cost)), cost.shape)
        data["goal"] = [float(v) for v in self.navmap.cell_to_world(cell)]
        return self._planner.waypoint_to((int(cell[0]), int(cell[1])), cfg.step)
