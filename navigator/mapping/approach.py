"""Approach before stop: drive toward what grounded the activity, then STOP.

In discrete VLN "stop at this node" ends an episode where the target is seen; in
continuous space the robot may see the target from across a room. When the activity is
grounded in a view, its 3-D points are read from depth: the pixels a
:class:`~navigator.scorers.base.PixelGrounder` marks (the semantic oracle), else the
centre third of the view (any scorer), keeping points that stand above the floor. A
pixel grounder is asked first for the phrase's head, the words before its first
preposition ("water the plant" of "water the plant beside the table"), so the robot
approaches the plant, not the table; when the head shows nothing, the whole phrase. The
approach goal is the navigable cell geodesically nearest the robot among those within
``distance`` metres of a target point; when no cell is that close, the cell closest to the
target points. The robot drives there (re-reading the points whenever the activity is
still grounded) and stops on arrival, or at once when no closer navigable point exists.

Nearness relations ("water the plant beside the blanket",
:func:`~navigator.instructions.relations.relation_of`): a pixel
grounder given the landmark keeps, of the head's points, those about as near the landmark's
points as the nearest one (the plant beside the blanket, not the one across the room).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from clipnav.navigator.instructions.relations import head_of
from clipnav.navigator.mapping.projection import CameraModel, back_project
from clipnav.navigator.scorers.base import GroundingScorer, PixelGrounder
from clipnav.sim.errors import ConfigError
from clipnav.sim.types import Observation
from scipy import ndimage
from scipy.spatial import cKDTree

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


@dataclass(frozen=True)
class ApproachConfig:
    """distance: stop within this many metres of the target's nearest seen point.
    min_gain: stop when the best goal is less than this much closer (metres) to the
    target than the robot is now. stride: pixel stride for back-projection."""

    distance: float = 1.0
    min_gain: float = 0.15
    stride: int = 2

    def __post_init__(self) -> None:
        if self.distance <= 0 or self.min_gain < 0:
            raise ConfigError(
                f"need distance > 0 and min_gain >= 0 m, got {self.distance}, {self.min_gain}"
            )
        if self.stride < 1:
            raise ConfigError(f"stride must be >= 1 pixel, got {self.stride}")


LANDMARK_SLACK = 0.5
"""Metres: head points this much farther from the landmark than the nearest one still count."""


def grounded_points(
    obs: Observation,
    view: int,
    phrase: str,
    scorer: GroundingScorer,
    camera: CameraModel,
    stride: int,
    landmark: str | None = None,
) -> np.ndarray:
    """(N, 2) world XY (metres) of the points that ground ``phrase`` in ``view``; with a
    pixel grounder and a ``landmark`` it shows, only the head points near the landmark."""
    depth = obs.views.depth
    if depth is None:
        raise ConfigError("approach-before-stop needs views.depth; render with depth=True")
    pts = back_project(depth[view], obs.pose, view, camera, stride)  # (H', W', 3)
    hh, ww = pts.shape[:2]
    if isinstance(scorer, PixelGrounder):
        head = head_of(phrase)
        mask = scorer.pixel_mask(obs.views, head)[view][::stride, ::stride]
        if head == phrase or not mask.any():
            mask = scorer.pixel_mask(obs.views, phrase)[view][::stride, ::stride]
    else:
        mask = np.zeros((hh, ww), dtype=bool)
        mask[hh // 3 : hh - hh // 3, ww // 3 : ww - ww // 3] = True
    keep = mask & (pts[..., 2] > camera.obstacle_height)
    if not keep.any():
        keep = mask
    xy = pts[keep][:, :2]
    if landmark is not None and isinstance(scorer, PixelGrounder) and len(xy):
        near = scorer.pixel_mask(obs.views, landmark)[view][::stride, ::stride]
        if near.any():
            xy = near_landmark(xy, pts[near][:, :2])
    return xy


def near_landmark(points: np.ndarray, landmark: np.ndarray) -> np.ndarray:
    """The ``points`` within ``LANDMARK_SLACK`` metres of the nearest one's distance to
    ``landmark`` (both (N, 2) XY)."""
    d, _ = cKDTree(landmark).query(points)
    return points[d <= d.min() + LANDMARK_SLACK]


def target_distance(navmap: NavMap, points: np.ndarray) -> np.ndarray:
    """(H, W) metres from each cell centre to the nearest cell holding a target point
    (Euclidean distance transform; inf when there are no points)."""
    if len(points) == 0:
        return np.full(navmap.shape, np.inf)
    h, w = navmap.shape
    rc = navmap.world_to_cell(points)
    rc = rc[(rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)]
    if len(rc) == 0:
        return np.full(navmap.shape, np.inf)
    grid = np.ones(navmap.shape, dtype=bool)
    grid[rc[:, 0], rc[:, 1]] = False
    return np.asarray(ndimage.distance_transform_edt(grid)) * navmap.resolution


def approach_goal(
    navmap: NavMap,
    geodesic: np.ndarray,
    points: np.ndarray,
    here: np.ndarray,
    config: ApproachConfig,
) -> tuple[int, int] | None:
    """The cell to drive to (see the module docstring), or None when the robot should
    stop where it is. ``geodesic``: (H, W) metres from the robot (inf: unreachable)."""
    to_target = target_distance(navmap, points)
    r, c = navmap.world_to_cell(navmap.nearest_free(here))
    now = float(to_target[r, c])
    if not np.isfinite(now) or now <= config.distance:
        return None
    reachable = np.isfinite(geodesic) & navmap.navigable
    close = reachable & (to_target <= config.distance)
    if close.any():
        cost = np.where(close, geodesic, np.inf)
    else:
        cost = np.where(reachable, to_target + 1e-3 * geodesic, np.inf)
    cell = np.unravel_index(int(np.argmin(cost)), cost.shape)
    if now - float(to_target[cell]) < config.min_gain:
        return None
    return (int(cell[0]), int(cell[1]))
