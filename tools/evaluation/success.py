"""Success for continuous REVERIE-style episodes.

A pose succeeds when the robot is closer than ``goal.radius`` metres (default 1.5) to the
target object's footprint (its box projected to the floor), ``distance < radius`` as
habitat-lab's ``Success`` and VLN-CE's ``OracleSuccess`` compare (a stop at exactly the
radius is not a success), **and** the object is visible from the pose in at least one of
the four cameras (a ray from the camera height reaches one of the object's geoms first,
within the cameras' vertical field of view). Goals without an object (R2R-CE) succeed
closer than the radius to ``goal.point``.
SR uses the STOP pose; OSR uses every sampled pose of the trajectory.
"""

from __future__ import annotations

import mujoco
import numpy as np
from clipnav.sim.geometry import distance_to_box
from clipnav.sim.scene import Scene
from clipnav.sim.visibility import geom_ids_by_label, object_visible
from clipnav.tools.episodes.episode import Goal


class SuccessChecker:
    """Checks the success condition against one scene's compiled geometry."""

    def __init__(self, scene: Scene, data: mujoco.MjData) -> None:
        self.scene = scene
        self.data = data
        self.geoms = geom_ids_by_label(scene.model)
        self.camera_height = scene.robot.camera_height

    def distance(self, xy: np.ndarray, goal: Goal) -> float:
        """Metres from ``xy`` to the goal's footprint (or point)."""
        if goal.object_id is None:
            return float(np.linalg.norm(np.asarray(xy[:2]) - np.asarray(goal.point)))
        return distance_to_box(
            np.asarray(xy[:2]), np.asarray(goal.position), np.asarray(goal.size), goal.yaw
        )

    def visible(self, xy: np.ndarray, goal: Goal) -> bool:
        if goal.object_id is None:
            return True
        obj = self.scene.meta.object(goal.object_id)
        ids = self.geoms.get(goal.object_id, np.zeros(0, dtype=np.int32))
        cam = np.array([float(xy[0]), float(xy[1]), self.camera_height])
        return object_visible(self.scene.model, self.data, obj, ids, cam)

    def at(self, xy: np.ndarray, goal: Goal) -> bool:
        """The success condition at one position (``distance < goal.radius``, visible)."""
        return self.distance(xy, goal) < goal.radius and self.visible(xy, goal)

    def ever(self, trajectory: np.ndarray, goal: Goal) -> bool:
        """Oracle success: the condition held at some sampled point of ``trajectory``."""
        pts = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
        near = [p for p in pts if self.distance(p, goal) < goal.radius]
        return any(self.visible(p, goal) for p in near)
