"""From depth images to the floor plan: back-projection and per-column free-space rays.

The robot's four cameras share one centre ``camera_height`` metres above the floor and
look along the base yaw plus ``CAMERA_YAW_OFFSETS``; each is a pinhole with a 90 degree
horizontal field of view. MuJoCo's depth is the distance along the optical axis (metres),
so pixel (row v, column u) of an ``H x W`` image is the point

    p = cam + d * (forward + x * right + y * up),
    x = (u + 0.5 - W / 2) / f,  y = (H / 2 - v - 0.5) / f,  f = (W / 2) / tan(hfov / 2),

with row 0 at the top of the image. A column's *free range* is how far the floor is seen
along its bearing: the horizontal distance to the first point that stands above
``obstacle_height`` (a wall, furniture), else to the farthest floor point, capped at
``max_range``. Everything in front of that along the column's bearing was seen free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import CAMERA_YAW_OFFSETS, RobotConfig

_DEFAULT_CAMERA_HEIGHT = RobotConfig().camera_height


@dataclass(frozen=True)
class CameraModel:
    """The robot's cameras: height above the floor (metres), horizontal field of view
    (radians), the range beyond which depth is not trusted (metres) and the height above
    the floor from which a point counts as an obstacle (metres)."""

    height: float = _DEFAULT_CAMERA_HEIGHT
    hfov: float = math.pi / 2.0
    max_range: float = 5.0
    obstacle_height: float = 0.1

    def __post_init__(self) -> None:
        if not 0.0 < self.height < 5.0:
            raise ConfigError(f"camera height must be in (0, 5) m, got {self.height}")
        if not 0.0 < self.hfov < math.pi:
            raise ConfigError(f"hfov must be in (0, pi) rad, got {self.hfov}")
        if self.max_range <= 0.0 or self.obstacle_height <= 0.0:
            raise ConfigError(
                f"max_range and obstacle_height must be > 0 m, got {self.max_range}, "
                f"{self.obstacle_height}"
            )

    def focal(self, width: int) -> float:
        """Focal length in pixels for an image ``width`` pixels wide."""
        return (width / 2.0) / math.tan(self.hfov / 2.0)

    def column_angles(self, width: int) -> np.ndarray:
        """(W,) bearing of each column's centre from the optical axis, radians,
        positive to the left (counter-clockwise, like yaw)."""
        u = np.arange(width, dtype=np.float64) + 0.5 - width / 2.0
        return -np.arctan(u / self.focal(width))


def view_heading(pose: Pose2D, view: int) -> float:
    """World yaw of camera ``view``'s optical axis, radians."""
    return pose.yaw + CAMERA_YAW_OFFSETS[view]


def back_project(
    depth: np.ndarray, pose: Pose2D, view: int, camera: CameraModel, stride: int = 1
) -> np.ndarray:
    """(H', W', 3) world points (metres) of one view's depth image ``(H, W)`` metres,
    every ``stride``-th row and column."""
    h, w = depth.shape
    f = camera.focal(w)
    rows = np.arange(0, h, stride)
    cols = np.arange(0, w, stride)
    x = (cols + 0.5 - w / 2.0) / f  # (W',) to the right
    y = (h / 2.0 - rows - 0.5) / f  # (H',) up
    d = depth[np.ix_(rows, cols)].astype(np.float64)  # (H', W')
    heading = view_heading(pose, view)
    fwd = np.array([math.cos(heading), math.sin(heading)])
    right = np.array([math.sin(heading), -math.cos(heading)])
    planar = fwd[None, None, :] + x[None, :, None] * right[None, None, :]  # (1, W', 2)
    xy = pose.xy[None, None, :] + d[..., None] * planar
    z = camera.height + d * y[:, None]
    return np.concatenate([xy, z[..., None]], axis=-1)


def free_ranges(
    depth: np.ndarray, camera: CameraModel, stride: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Per sampled column: (bearing from the optical axis in radians, free range in
    metres); see the module docstring. Both (W',)."""
    h, w = depth.shape
    f = camera.focal(w)
    cols = np.arange(0, w, stride)
    x = (cols + 0.5 - w / 2.0) / f
    y = (h / 2.0 - np.arange(h) - 0.5) / f  # (H,)
    d = depth[:, cols].astype(np.float64)  # (H, W')
    horizontal = d * np.sqrt(1.0 + x[None, :] ** 2)
    z = camera.height + d * y[:, None]
    obstacle = z > camera.obstacle_height
    blocked = np.where(obstacle, horizontal, np.inf).min(axis=0)
    floor_reach = np.where(~obstacle, horizontal, 0.0).max(axis=0)
    reach = np.where(np.isfinite(blocked), blocked, floor_reach)
    return -np.arctan(x), np.minimum(reach, camera.max_range)


def ray_cells(
    origin: np.ndarray, bearings: np.ndarray, ranges: np.ndarray, step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Sample points every ``step`` metres along rays from ``origin`` (2,) with world
    ``bearings`` (R,) radians to ``ranges`` (R,) metres. Returns (N, 2) points and (N,)
    the index of the ray each came from."""
    n = int(math.ceil(float(ranges.max(initial=0.0)) / step)) + 1
    t = np.arange(n) * step  # (n,)
    keep = t[None, :] <= ranges[:, None]  # (R, n)
    dirs = np.stack([np.cos(bearings), np.sin(bearings)], axis=1)  # (R, 2)
    pts = origin[None, None, :] + t[None, :, None] * dirs[:, None, :]  # (R, n, 2)
    ray = np.broadcast_to(np.arange(len(bearings))[:, None], keep.shape)
    return pts[keep], ray[keep]
