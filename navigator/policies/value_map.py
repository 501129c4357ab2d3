"""Value-map navigator: VLFM-style frontier exploration guided by grounding scores.

Per decision (thresholds, budget, breakdown and approach distance come from the
:class:`~navigator.policies.clip_nav_config.ClipNavConfig` it is given; the breakdown, the
keyphrase schedule and the budget are :class:`~navigator.policies.base.InstructionPolicy`'s,
as CLIP-Nav's, and only the exploration differs): score every phrase of the
instruction (keyphrases and activity) on the four views with any
:class:`~navigator.scorers.base.GroundingScorer`; project the scores onto the navmap
cells each view shows (:mod:`navigator.mapping.value_grid`) and mark those cells explored
(:mod:`navigator.mapping.coverage`). Keyphrases advance and the activity stops the episode
with CLIP-Nav's thresholds (:mod:`navigator.policies.clip_nav`), the stop preceded by an approach
toward the grounded points (:mod:`navigator.mapping.approach`); a target that is no longer
grounded on arrival is dropped, and one where the last keyphrase (the room) was not
grounded near it or near the robot is ignored (``context_gate``). A keyphrase with an
ordinal ("the second bedroom") counts only at the instance of that rank by distance from
the start (:mod:`navigator.mapping.instances`, ``count_ordinals``): until it is seen, the
other instances' values are masked out of the guide, and afterwards out of the context gate.
Otherwise the robot heads for the frontier (:mod:`navigator.mapping.frontiers`) of highest
utility

    u(f) = V(f) + context_weight * max_{earlier keyphrases} V'(f)
           + gain_weight * min(A(f), max_gain) - distance_weight * d(f)

with ``V(f)`` the current phrase's best value within ``value_radius`` of the frontier
cell, ``A(f)`` its opening (unexplored navigable square metres behind it) and ``d(f)``
its path cost (metres, longer near walls), one straight line-of-sight segment of at most
``step`` metres per decision (:mod:`navigator.mapping.planning`), aimed up to ``overshoot``
metres past the frontier into the unseen space behind it. Earlier keyphrases (usually the
room) keep pulling toward where they were seen while the object is searched. With no
frontier left the robot goes to the best-valued cell it has not stood near.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.navigator.base import Decision, NavContext, NavigatorMaps, decision
from clipnav.navigator.instructions.llm import LLMConfig
from clipnav.navigator.mapping.approach import ApproachConfig, approach_goal, grounded_points
from clipnav.navigator.mapping.coverage import ExploredMap, footprints
from clipnav.navigator.mapping.frontiers import Frontier, beyond_frontier, frontier_clusters
from clipnav.navigator.mapping.instances import Ordinals
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.mapping.value_grid import ValueMap
from clipnav.navigator.policies.base import NOT_RESET, InstructionPolicy, NavmapCache
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.types import STOP, Action, Observation, Waypoint
from scipy import ndimage

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap

Outcome = tuple[Action, Decision]
"""What a mode returns when it acts."""


@dataclass
class ValueMapState:
    """One episode of the value map beyond its keyphrase schedule (the base's episode)."""

    phrases: list[str]
    """the keyphrases and the activity, each once: one value grid each"""
    explored: ExploredMap
    values: ValueMap
    ordinals: Ordinals
    start_distance: np.ndarray | None = None
    """(H, W) path metres from the start pose (set by the first decision)"""
    visited: list[tuple[float, float]] = field(default_factory=list)
    target: np.ndarray | None = None
    """(N, 2) points being approached, metres; None: exploring"""
    rejected: list[np.ndarray] = field(default_factory=list)
    """centres of looked-at, not confirmed targets"""
    frontiers: list[tuple[Frontier, float]] = field(default_factory=list)
    """the last decision's frontiers with their utility, for traces"""

    def was_rejected(self, points: np.ndarray) -> bool:
        """Whether ``points`` (N, 2) centre within a metre of a rejected target's."""
        centre = points.mean(axis=0)
        return any(np.linalg.norm(centre - r) < 1.0 for r in self.rejected)

    def may_retarget(self, points: np.ndarray, radius: float) -> bool:
        """Whether ``points`` may replace the target being approached: there is none, or
        they lie within ``radius`` metres of it (the same thing seen again, not another
        view's grounding pulling the robot elsewhere)."""
        if self.target is None:
            return True
        apart = float(np.linalg.norm(points.mean(axis=0) - self.target.mean(axis=0)))
        return apart <= radius

    def reject_target(self) -> None:
        """The target, looked at from close by, is not confirmed: never approach it again."""
        if self.target is not None:
            self.rejected.append(self.target.mean(axis=0))
        self.target = None


class ValueMapNavigator(InstructionPolicy):
    """See the module docstring; needs depth (and what its scorer needs)."""

    name = "value-map"

    def __init__(
        self,
        scorer: GroundingScorer,
        policy: ClipNavConfig = ClipNavConfig(),  # noqa: B008 - frozen, so safe to share
        config: ValueMapConfig = ValueMapConfig(),
        llm: LLMConfig | None = None,
    ) -> None:
        super().__init__(scorer, policy, llm)
        self.config = config
        self.approach = ApproachConfig(distance=policy.continuous.approach_distance)
        self._planners = NavmapCache(Planner)
        self._state: ValueMapState | None = None

    @staticmethod
    def _needs_depth(policy: ClipNavConfig) -> bool:
        return True  # the value grids and the explored cells come from depth

    def config_dict(self) -> dict[str, Any]:
        return {
            "navigator": self.name,
            "scorer": self.scorer.name,
            "policy": self.policy.flat(),
            **asdict(self.config),
        }

    @property
    def state(self) -> ValueMapState:
        """This episode's state; RuntimeError before :meth:`reset`."""
        if self._state is None:
            raise RuntimeError(NOT_RESET)
        return self._state

    def _start(self, context: NavContext) -> None:
        navmap = context.navmap
        self._planner = self._planners.get(navmap)
        phrases = list(dict.fromkeys([*self.keyphrases, self.activity]))
        self._state = ValueMapState(
            phrases=phrases,
            explored=ExploredMap(navmap),
            values=ValueMap(navmap.shape, phrases),
            ordinals=Ordinals(self.keyphrases, self.config.count_ordinals),
        )

    def _decision_data(self) -> dict[str, Any]:
        return {
            "keyphrase_index": self.episode.k,
            "keyphrase": self.phrase,
            "ac_threshold": self.ac_threshold,
        }

    def guide(self) -> np.ndarray:
        """(H, W) the value that guides exploration now (see the module docstring)."""
        s, k = self.state, self.episode.k
        value = s.values.of(self.phrase) * s.ordinals.mask(k)
        if k and self.config.context_weight > 0:
            context = np.max(
                [s.values.of(p) * s.ordinals.mask(i) for i, p in enumerate(self.keyphrases[:k])],
                axis=0,
            )
            value += self.config.context_weight * context
        return value

    def maps(self) -> NavigatorMaps:
        """The guiding value map, the explored cells and the last decision's frontiers."""
        s, navmap = self.state, self.episode.navmap
        cells = np.array([f.cell for f, _ in s.frontiers], dtype=np.int64).reshape(-1, 2)
        return NavigatorMaps(
            value=np.clip(self.guide(), 0.0, 1.0),
            explored=s.explored.seen.copy(),
            frontiers=navmap.cell_to_world(cells).reshape(-1, 2),
            utilities=np.array([u for _, u in s.frontiers], dtype=np.float64),
        )

    def _decide(self, obs: Observation, step: int, data: dict[str, Any]) -> Outcome:
        scores = self._look(obs, step)
        kgs = scores[:, self.state.values.index(self.phrase)]
        ac = scores[:, self.state.values.index(self.activity)]
        data.update(
            kgs=[float(v) for v in kgs], ac_scores=[float(v) for v in ac], ac_score=float(ac.max())
        )
        self._check_activity(obs, ac, data)
        approach = self._continue_approach(obs.pose, step, ac, data)
        if approach is not None:
            return approach
        return self._explore(obs, step, kgs, data)

    # ---- the modes

    def _look(self, obs: Observation, step: int) -> np.ndarray:
        """(4 views, n phrases) scores, fused into the value grids over the cells the
        views show (also marked explored); the distances from here."""
        s, navmap, pose = self.state, self.episode.navmap, obs.pose
        scores = self.scorer.score(obs.views, s.phrases)  # [4 views, n_phrases]
        prints = footprints(obs.views.depth, pose, self.policy.camera, navmap, self.config.stride)
        s.explored.update(prints)
        s.values.update(prints, scores)
        self._planner.plan_from(pose.xy)
        if step == 0:
            s.start_distance = self._planner.distance.copy()
        s.visited.append((pose.x, pose.y))
        return scores

    def _check_activity(self, obs: Observation, ac: np.ndarray, data: dict[str, Any]) -> None:
        """The activity grounded where it may stop the episode: its points become the
        target, unless rejected before, another than the one approached, or out of
        context."""
        may_stop = self.episode.in_activity or not self.policy.stop_after_last_keyphrase
        if not (may_stop and ac.max() >= self.ac_threshold):
            return
        view = int(np.argmax(ac))
        camera, stride = self.policy.camera, self.approach.stride
        points = grounded_points(obs, view, self.activity, self.scorer, camera, stride)
        if (
            len(points)
            and not self.state.was_rejected(points)
            and self.state.may_retarget(points, self.config.retarget_radius)
            and self._in_context(points, obs.pose.xy, data)
        ):
            data["chosen_view"] = CAMERA_NAMES[view]
            self.state.target = points

    def _continue_approach(
        self, pose: Pose2D, step: int, ac: np.ndarray, data: dict[str, Any]
    ) -> Outcome | None:
        """The next approach action; None when there is no target, or when the target,
        looked at from close by, is not confirmed (it is rejected, exploration goes on)."""
        s = self.state
        if s.target is None:
            return None
        goal = approach_goal(
            self.episode.navmap, self._planner.distance, s.target, pose.xy, self.approach
        )
        wp = None if goal is None else self._planner.waypoint_to(goal, self.config.step)
        if goal is None or wp is None:
            if ac.max() < self.config.confirm_ratio * self.ac_threshold:
                s.reject_target()
                data["rejected_target"] = True
                return None
            return STOP, decision(step, "stop", pose, stop_reason="activity_grounded", data=data)
        data["approach_goal"] = [float(v) for v in self.episode.navmap.cell_to_world(goal)]
        return Waypoint(*wp), decision(step, "approach", pose, waypoint=wp, data=data)

    def _explore(
        self, obs: Observation, step: int, kgs: np.ndarray, data: dict[str, Any]
    ) -> Outcome:
        """Advance when the keyphrase is grounded (at the right instance), then a waypoint
        toward the best frontier, else toward the best unvisited value."""
        if (
            not self.episode.in_activity
            and kgs.max() >= self.policy.kgs_threshold
            and self._counts_here(obs, kgs, data)
        ):
            data["advanced_to"] = self.advance()
        wp = self._frontier_waypoint(obs.pose, data)
        if wp is None:
            return STOP, decision(step, "stop", obs.pose, stop_reason="no_waypoint", data=data)
        return Waypoint(*wp), decision(step, "waypoint", obs.pose, waypoint=wp, data=data)

    # ---- helpers of the modes

    def _counts_here(self, obs: Observation, kgs: np.ndarray, data: dict[str, Any]) -> bool:
        """Whether the current keyphrase's grounding counts (:class:`Ordinals`)."""
        s, k = self.state, self.episode.k
        if k not in s.ordinals.of:
            return True
        if s.start_distance is None:  # set by the first decision's look
            raise RuntimeError("ordinals need the distances from the start")
        view = int(np.argmax(kgs))
        cam, stride = self.policy.camera, self.approach.stride
        points = grounded_points(obs, view, self.phrase, self.scorer, cam, stride)
        return s.ordinals.counts(k, points, self.episode.navmap, s.start_distance, data)

    def _in_context(self, points: np.ndarray, here: np.ndarray, data: dict[str, Any]) -> bool:
        """Whether the last keyphrase was grounded near ``points`` or near the robot
        (``here``, metres; see context_gate)."""
        if self.config.context_gate <= 0 or self.keyphrases[-1] == self.activity:
            return True
        s, navmap = self.state, self.episode.navmap
        points = np.vstack([points, here[None, :]])
        r = max(1, int(round(self.config.context_radius / navmap.resolution)))
        last = len(self.keyphrases) - 1
        value = s.values.of(self.keyphrases[last]) * s.ordinals.mask(last)
        near = ndimage.maximum_filter(value, size=2 * r + 1)
        rc = navmap.world_to_cell(points)
        h, w = navmap.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        context = float(near[rc[ok, 0], rc[ok, 1]].max(initial=0.0))
        data["target_context"] = context
        return context >= self.config.context_gate

    def _frontier_waypoint(self, pose: Pose2D, data: dict[str, Any]) -> tuple[float, float] | None:
        """Waypoint toward the best frontier, else toward the best unvisited value."""
        cfg, s, navmap, planner = self.config, self.state, self.episode.navmap, self._planner
        dist = planner.distance
        guide = self.guide()
        r = max(1, int(round(cfg.value_radius / navmap.resolution)))
        local = ndimage.maximum_filter(guide, size=2 * r + 1)
        clusters = frontier_clusters(s.explored.seen, navmap.navigable, cfg.min_frontier)
        cell_area = navmap.resolution**2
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
        s.frontiers = [(f, u) for u, f in ranked]
        data["frontiers"] = len(ranked)
        for utility, f in ranked:
            wp = None
            beyond = beyond_frontier(navmap, s.explored.seen, dist, f.cell, pose.xy, cfg.overshoot)
            if beyond is not None:
                wp = planner.waypoint_to(beyond, cfg.step)
            if wp is None:
                wp = planner.waypoint_to(f.cell, cfg.step)
            if wp is not None:
                data["goal"] = [float(v) for v in navmap.cell_to_world(f.cell)]
                data["goal_utility"] = utility
                return wp
        return best_unvisited(navmap, planner, guide, s.visited, cfg, data)


def best_unvisited(
    navmap: NavMap,
    planner: Planner,
    guide: np.ndarray,
    visited: list[tuple[float, float]],
    cfg: ValueMapConfig,
    data: dict[str, Any],
) -> tuple[float, float] | None:
    """With no frontier left: a waypoint toward the reachable cell of the best ``guide``
    (H, W) value less distance cost, farther than ``visited_radius`` from where the robot
    stood (``visited``, metres; the planner planned from here); None when there is none."""
    ok = np.isfinite(planner.distance) & navmap.navigable
    if visited:
        cells = navmap.world_to_cell(np.asarray(visited))
        stood = np.zeros(navmap.shape, dtype=bool)
        stood[cells[:, 0], cells[:, 1]] = True
        near = ndimage.distance_transform_edt(~stood) * navmap.resolution
        ok &= near > cfg.visited_radius
    if not ok.any():
        return None
    cost = np.where(ok, guide - cfg.distance_weight * planner.distance, -np.inf)
    cell = np.unravel_index(int(np.argmax(cost)), cost.shape)
    data["goal"] = [float(v) for v in navmap.cell_to_world(cell)]
    return planner.waypoint_to((int(cell[0]), int(cell[1])), cfg.step)
