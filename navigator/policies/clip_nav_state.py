"""CLIP-Nav's episode state (:class:`ClipNavState`: its mode, nodes and Seq's backtracking
bookkeeping), what one decision sees (:class:`Look`), the view choice with its fallbacks
(:func:`choose_view`) and the legs of a return (:func:`return_leg`); the policy is
:mod:`navigator.policies.clip_nav`."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.navigator.base import Decision, decision
from clipnav.navigator.mapping.coverage import ExploredMap
from clipnav.navigator.mapping.instances import Ordinals
from clipnav.navigator.mapping.memory import most_unexplored
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.mapping.waypoints import WaypointChooser
from clipnav.navigator.policies.anchor import AnchorTrail
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.sim.geometry import Pose2D
from clipnav.sim.types import STOP, Action, Observation, Waypoint

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap

Point = tuple[float, float]
"""A position, metres."""
Outcome = tuple[Action, Decision]
"""What a mode returns when it acts."""


class Mode(Enum):
    """What the robot is doing between decisions."""

    EXPLORE = "explore"
    """choosing a view at every decision"""
    RETURN = "return"
    """driving back to :attr:`ClipNavState.return_to`, leg by leg (Seq backtracking)"""
    APPROACH = "approach"
    """driving toward :attr:`ClipNavState.target`, the grounded activity's points"""


@dataclass
class ClipNavState:
    """One episode of CLIP-Nav beyond its keyphrase schedule (the base's episode)."""

    explored: ExploredMap | None
    """memory: the navmap cells the cameras have seen"""
    ordinals: Ordinals
    """rank_ordinals: the instances seen of each keyphrase with an ordinal"""
    relation: tuple[str, str] | None
    """confirm_landmark: the activity's (head, landmark), if it has a nearness relation"""
    relation_thresholds: np.ndarray
    """(0,) or (2,): the head's and the landmark's activity thresholds"""
    mode: Mode = Mode.EXPLORE
    target: np.ndarray | None = None
    """APPROACH: (N, 2) points of the grounded activity, metres"""
    return_to: Point | None = None
    """RETURN: the node or anchor driven back to"""
    trail: AnchorTrail | None = None
    """backtrack_to_anchor: the anchor of the last grounded keyphrase and the trail since"""
    start_distance: np.ndarray | None = None
    """rank_ordinals: (H, W) path metres from the start pose"""
    hinted: int = -1
    """the last keyphrase whose hint view was tried"""
    nodes: list[tuple[Point, float]] = field(default_factory=list)
    """(position, chosen KGS) of every node, for the SGS"""
    since_advance: int = 0
    """nodes since the keyphrase last changed"""
    best_sgs: float = 0.0
    """the best SGS of the current keyphrase"""
    visited: list[Point] = field(default_factory=list)
    excluded: list[Point] = field(default_factory=list)
    """nodes of abandoned branches, never chosen again"""
    backtracks: int = 0

    def approach(self, points: np.ndarray) -> None:
        """Drive toward ``points`` from now on (a return in progress is dropped)."""
        self.mode, self.target, self.return_to = Mode.APPROACH, points, None

    def begin_return(self, to: Point) -> None:
        self.mode, self.return_to = Mode.RETURN, to

    def end_return(self) -> None:
        self.mode, self.return_to = Mode.EXPLORE, None

    def sgs_backtrack(self, cfg: ClipNavConfig, data: dict[str, Any]) -> Point | None:
        """Seq CLIP-Nav: SGS over the last n nodes of the current keyphrase. Backtrack k
        nodes when it falls below the threshold after having reached it (the trail was
        found and then lost), excluding the abandoned branch: the node to go back to;
        else None."""
        n = min(cfg.sgs_window, self.since_advance)
        sgs = float(np.mean([score for _, score in self.nodes[-n:]]))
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

    def anchor_backtrack(self, max_backtracks: int, data: dict[str, Any]) -> Point | None:
        """backtrack_to_anchor: exclude the trail and return to its anchor (the node the
        return leaves from); None when the backtracks are spent."""
        if self.trail is None or self.backtracks >= max_backtracks:
            return None
        self.excluded.extend(self.trail.nodes[1:])  # the anchor itself stays allowed
        self.trail.nodes.clear()
        self.backtracks += 1
        data["backtracks"] = self.backtracks
        self.begin_return(self.trail.position)
        return self.nodes[-1][0]


@dataclass(frozen=True)
class MapTools:
    """What CLIP-Nav builds once per navmap (the planner only for the modes that plan)."""

    chooser: WaypointChooser
    planner: Planner | None


@dataclass
class Look:
    """What one decision sees: its step and pose, the scores and the record's data."""

    obs: Observation
    step: int
    data: dict[str, Any]
    scores: np.ndarray
    """(4 views, 2 to 5): phrase, activity, [anchor phrase], [relation head, landmark]"""
    grounded: np.ndarray
    """(4,) bool: the views where the activity is grounded"""

    @property
    def pose(self) -> Pose2D:
        return self.obs.pose

    @property
    def here(self) -> Point:
        return (self.obs.pose.x, self.obs.pose.y)

    def outcome(self, action: str, wp: Point | None = None, stop: str | None = None) -> Outcome:
        """This decision's action and record: a waypoint ``wp`` (of kind ``action``:
        waypoint, backtrack, approach), else STOP for reason ``stop``."""
        record = decision(
            self.step, action, self.pose, waypoint=wp, stop_reason=stop, data=self.data
        )
        return (STOP if wp is None else Waypoint(*wp)), record


def choose_view(
    state: ClipNavState,
    chooser: WaypointChooser,
    pose: Pose2D,
    kgs: np.ndarray,
    prefer: int | None,
    options: ContinuousConfig,
) -> tuple[int, Point | None]:
    """Best-scoring view (``kgs``: (4,)) that has a waypoint (the ``prefer`` view first),
    avoiding visited and excluded nodes; when no view has one, allow visited nodes, then
    anything, then nearer waypoints (never a dead stop while the map has a way out). With
    memory and no preferred view, the most unexplored space among near-ties."""
    order = [int(v) for v in np.argsort(-kgs, kind="stable")]
    if prefer is not None:
        order = [prefer] + [v for v in order if v != prefer]
    elif state.explored is not None:
        found = most_unexplored(
            chooser,
            state.explored,
            pose,
            kgs,
            order,
            state.visited + state.excluded,
            gain_radius=options.gain_radius,
            tie_margin=options.tie_margin,
        )
        if found[1] is not None:
            return found
    for avoid in (state.visited + state.excluded, state.excluded, []):
        for view in order:
            wp = chooser.best(pose, view, avoid=avoid)
            if wp is not None:
                return view, wp
    return chooser.way_out(pose, order) or (-1, None)


def return_leg(state: ClipNavState, planner: Planner, navmap: NavMap, here: Point) -> Point | None:
    """The next straight segment of the planner's path from ``here`` back to
    ``state.return_to`` (the anchor, or the node Seq CLIP-Nav backtracks to); None (and the
    return ends) when the robot is there or the path cannot be driven."""
    if state.return_to is None:
        raise RuntimeError("no return in progress")
    goal = np.asarray(state.return_to)
    if float(np.linalg.norm(goal - np.asarray(here))) < 0.3:
        state.end_return()
        return None
    planner.plan_from(np.asarray(here))
    cell = navmap.world_to_cell(navmap.nearest_free(goal))
    wp = planner.waypoint_to((int(cell[0]), int(cell[1])), 2.5)
    if wp is None:
        state.end_return()
    return wp
