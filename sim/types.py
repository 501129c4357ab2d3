"""What the agent and the simulator exchange, without mujoco: actions and observations.

An action is a :class:`Waypoint` (drive there) or :data:`STOP` (end the episode); an
observation is the four camera views (:class:`Views`) and the robot's pose
(:class:`~sim.geometry.Pose2D`, re-exported here). Navigators import these from here, so
importing a navigator does not import mujoco (:mod:`sim.env` uses the same types).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.errors import ControlError
from clipnav.sim.geometry import Pose2D as Pose2D  # re-exported: part of an observation

__all__ = ["STOP", "Action", "Observation", "Pose2D", "Stop", "Views", "Waypoint"]


@dataclass(frozen=True)
class Waypoint:
    """Action: drive to (x, y), metres, world frame."""

    x: float
    y: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.x) and math.isfinite(self.y)):
            raise ControlError(f"Waypoint needs finite metres, got ({self.x!r}, {self.y!r})")

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y], dtype=np.float64)


class Stop:
    """Action: end the episode here. Use the singleton :data:`STOP`."""

    _instance: Stop | None = None

    def __new__(cls) -> Stop:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "STOP"


STOP = Stop()
Action = Waypoint | Stop


@dataclass
class Views:
    """One render of the four cameras, in ``CAMERA_NAMES`` order.

    rgb: (4, H, W, 3) uint8. depth: (4, H, W) float32 metres, or None.
    segmentation: (4, H, W) int32 geom ids (-1 background), or None.
    """

    rgb: np.ndarray
    depth: np.ndarray | None = None
    segmentation: np.ndarray | None = None


@dataclass
class Observation:
    """The four camera views and the robot's pose (x, y metres; yaw radians)."""

    views: Views
    pose: Pose2D
