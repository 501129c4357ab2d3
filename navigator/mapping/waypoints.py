"""Candidate waypoints in a chosen camera's view.

The continuous stand-in for "the navigable viewpoint seen in the CLIP-chosen image": the
navigable points inside the camera's 90 degree sector, in line of sight, 1-2.5 m away
(Matterport's viewpoint spacing); the rule picks the one nearest the point at the
preferred distance along the view's centre line, skipping points near visited nodes.

Lines of sight start at the robot, or at the navigable point nearest it when it stands
outside the navigable cells (a drive blocked against a wall ends inside the clearance
margin); otherwise every line would start in an occupied cell and no view would have a
waypoint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D, wrap_angle
from clipnav.sim.robot import CAMERA_YAW_OFFSETS

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap

SHORT_STEP = 0.3
"""Metres: the nearest a waypoint may be when no view has one ``min_distance`` away (a
start in a narrow passage that bends within a metre)."""


@dataclass(frozen=True)
class WaypointConfig:
    """Distances in metres; ``half_fov`` in radians (45 deg: each camera's half width).

    visited_radius: candidates closer than this to a visited or excluded node are skipped.
    sample_spacing: spacing of the candidate lattice over navigable space.
    """

    min_distance: float = 1.0
    """(``SHORT_STEP`` when no view has a waypoint this far: see ``way_out``)"""
    max_distance: float = 2.5
    preferred_distance: float = 1.75
    half_fov: float = math.pi / 4.0
    visited_radius: float = 0.6
    sample_spacing: float = 0.15

    def __post_init__(self) -> None:
        if not 0 < self.min_distance <= self.preferred_distance <= self.max_distance:
            raise ConfigError(
                "need 0 < min_distance <= preferred_distance <= max_distance, got "
                f"{self.min_distance}, {self.preferred_distance}, {self.max_distance}"
            )
        if not 0 < self.half_fov <= math.pi:
            raise ConfigError(f"half_fov must be in (0, pi], got {self.half_fov}")
        if self.visited_radius < 0 or self.sample_spacing <= 0:
            raise ConfigError("visited_radius must be >= 0 and sample_spacing > 0")


class WaypointChooser:
    """Precomputes a lattice of navigable points once per map; queries are vectorised."""

    def __init__(self, navmap: NavMap, config: WaypointConfig = WaypointConfig()) -> None:
        self.navmap = navmap
        self.config = config
        pts = navmap.free_points()
        keys = np.floor(pts / config.sample_spacing).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        self.points = pts[np.sort(first)]  # (K, 2) metres

    def candidates(
        self,
        pose: Pose2D,
        view: int,
        avoid: Sequence[tuple[float, float]] = (),
        min_distance: float | None = None,
    ) -> np.ndarray:
        """(C, 2) navigable points in camera ``view``'s sector, in line of sight, ranked
        best first by distance to the preferred point on the view's centre line."""
        cand = self._ranked(pose, view, avoid, min_distance)
        origin = self.navmap.nearest_free(pose.xy)
        los = [i for i, p in enumerate(cand) if self.navmap.grid_line_of_sight(origin, p)]
        return cand[los]

    def _ranked(
        self,
        pose: Pose2D,
        view: int,
        avoid: Sequence[tuple[float, float]] = (),
        min_distance: float | None = None,
    ) -> np.ndarray:
        """The best (up to) 64 points of the sector before the line-of-sight test."""
        cfg = self.config
        heading = pose.yaw + CAMERA_YAW_OFFSETS[view]
        d = self.points - pose.xy
        dist = np.hypot(d[:, 0], d[:, 1])
        bearing = np.arctan2(d[:, 1], d[:, 0]) - heading
        bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
        sel = (
            (dist >= (cfg.min_distance if min_distance is None else min_distance))
            & (dist <= cfg.max_distance)
            & (np.abs(bearing) <= cfg.half_fov)
        )
        if len(avoid) and cfg.visited_radius > 0:
            av = np.asarray(avoid, dtype=np.float64).reshape(-1, 2)
            near = np.min(np.linalg.norm(self.points[:, None, :] - av[None], axis=2), axis=1)
            sel &= near >= cfg.visited_radius
        cand = self.points[sel]
        if len(cand) == 0:
            return cand
        target = pose.xy + cfg.preferred_distance * np.array([math.cos(heading), math.sin(heading)])
        order = np.argsort(np.linalg.norm(cand - target, axis=1), kind="stable")
        return cand[order[:64]]

    def best(
        self,
        pose: Pose2D,
        view: int,
        avoid: Sequence[tuple[float, float]] = (),
        min_distance: float | None = None,
    ) -> tuple[float, float] | None:
        """The rule's waypoint in ``view`` (``candidates(...)[0]``, testing line of sight
        only until one passes), or None if the view has no candidate."""
        origin = self.navmap.nearest_free(pose.xy)
        for p in self._ranked(pose, view, avoid, min_distance):
            if self.navmap.grid_line_of_sight(origin, p):
                return (float(p[0]), float(p[1]))
        return None

    def way_out(self, pose: Pose2D, order: Sequence[int]) -> tuple[int, tuple[float, float]] | None:
        """(view, waypoint) at least ``SHORT_STEP`` away in the first view of ``order``
        that has one, visited or not: for when no view has a waypoint ``min_distance``
        away. None only when nothing in line of sight is navigable."""
        for view in order:
            wp = self.best(pose, view, min_distance=SHORT_STEP)
            if wp is not None:
                return view, wp
        return None

    def random(
        self, pose: Pose2D, rng: np.random.Generator, avoid: Sequence[tuple[float, float]] = ()
    ) -> tuple[float, float] | None:
        """A uniformly random candidate from any of the four views (random-walk baseline);
        the nearer ones (``SHORT_STEP``) when no view has a candidate."""
        views = range(len(CAMERA_YAW_OFFSETS))
        for near in (None, SHORT_STEP):
            pools = [self.candidates(pose, v, avoid, near) for v in views]
            if any(len(p) for p in pools):
                allc = np.concatenate([p for p in pools if len(p)], axis=0)
                p = allc[int(rng.integers(len(allc)))]
                return (float(p[0]), float(p[1]))
        return None


def heading_to(pose: Pose2D, xy: tuple[float, float]) -> float:
    """Relative bearing (radians) of ``xy`` from the pose's heading."""
    return wrap_angle(math.atan2(xy[1] - pose.y, xy[0] - pose.x) - pose.yaw)
