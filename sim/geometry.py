"""Small geometric value types and pure helpers shared by the simulator and the agent."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.errors import ConfigError


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position in metres, yaw in radians counter-clockwise from +x."""

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"Pose2D.{name} must be finite, got {value!r}")

    @property
    def xy(self) -> np.ndarray:
        """Position as a (2,) float64 array, metres."""
        return np.array([self.x, self.y], dtype=np.float64)

    def as_list(self) -> list[float]:
        return [float(self.x), float(self.y), float(self.yaw)]

    @classmethod
    def parse(cls, text: str) -> Pose2D:
        """Parse ``"X,Y,YAW"``: metres, metres, and radians, or degrees with a ``deg``
        suffix (``"1.5,2,90deg"``)."""
        parts = text.split(",")
        how = (
            "X,Y,YAW: three finite numbers, metres, metres, radians (or degrees with a deg "
            "suffix), e.g. 1.5,2.0,0.0 or 1.5,2.0,90deg"
        )
        if len(parts) != 3:
            raise ConfigError(f"pose must be {how}; got {text!r} ({len(parts)} values)")
        yaw_text = parts[2].strip().lower()
        degrees = yaw_text.endswith("deg")
        try:
            x, y = float(parts[0]), float(parts[1])
            yaw = float(yaw_text.removesuffix("deg"))
        except ValueError:
            raise ConfigError(f"pose must be {how}; got {text!r}") from None
        if degrees:
            yaw = math.radians(yaw)
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ConfigError(f"pose must be {how}; got {text!r} (not finite)")
        return cls(x, y, yaw)


def wrap_angle(angle: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def polyline_length(points: np.ndarray) -> float:
    """Length in metres of a (N, 2) or (N, 3) polyline; 0 for fewer than two points."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Even-odd rule test of a (2,) point against a (N, 2) polygon."""
    x, y = float(point[0]), float(point[1])
    poly = np.asarray(polygon, dtype=np.float64)
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        xi, yi = poly[i]
        xj, yj = poly[j]
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


def box_footprint(center: np.ndarray, size: np.ndarray, yaw: float) -> np.ndarray:
    """Corners (4, 2) of a box's footprint: centre (x, y), full size (sx, sy), yaw radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = float(size[0]) / 2.0, float(size[1]) / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(center[:2], dtype=np.float64)


def distance_to_box(point: np.ndarray, center: np.ndarray, size: np.ndarray, yaw: float) -> float:
    """Distance in metres from a (2,) point to a box footprint (0 inside)."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(point[:2], dtype=np.float64) - np.asarray(center[:2], dtype=np.float64)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    half = np.array([float(size[0]) / 2.0, float(size[1]) / 2.0])
    excess = np.maximum(np.abs(local) - half, 0.0)
    return float(np.linalg.norm(excess))
