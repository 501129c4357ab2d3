"""Is an object visible from a camera position? Ray casts against the compiled scene.

The robot's four 90 degree cameras cover 360 degrees horizontally, so only the vertical
field of view limits what can be seen: an object is visible when at least one ray from
the camera to a sample point of its box (``SceneObject`` position, size, yaw) first hits
one of the object's own geoms, within +-vertical_fov/2 of the horizon. ``mj_ray`` hits
the real triangles of meshes (visual-only ones too) and skips geoms with alpha 0.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from clipnav.sim.errors import SceneError
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.scene import SceneMeta, SceneObject
from numpy.typing import ArrayLike

_INSET = 0.8
"""Box sample points sit this fraction of the way from the centre to corners and faces."""


def geom_ids_by_label(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Geom ids (sorted int32 arrays) per name prefix before the first ``/``
    (``obj_17/frame`` -> ``obj_17``); unnamed geoms are left out."""
    groups: dict[str, list[int]] = {}
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        if name:
            groups.setdefault(name.split("/", 1)[0], []).append(g)
    return {k: np.asarray(v, dtype=np.int32) for k, v in groups.items()}


def box_sample_points(obj: SceneObject) -> np.ndarray:
    """(16, 3) world points on an object's box, metres: centre, top centre, the six face
    centres and the eight corners, faces and corners inset by ``_INSET``."""
    half = np.asarray(obj.size, dtype=np.float64) / 2.0 * _INSET
    signs = np.array(
        [[0, 0, 0], [0, 0, 1 / _INSET]]
        + [[s if i == a else 0 for i in range(3)] for a in range(3) for s in (-1, 1)]
        + [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
        dtype=np.float64,
    )
    local = signs * half
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return local @ rot.T + np.asarray(obj.position, dtype=np.float64)


def robot_camera_xyz(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(3,) world position of the robot's cameras (they share one centre), metres;
    ``data`` must be forwarded (``mj_forward``) since the last pose change."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, f"robot/cam_{CAMERA_NAMES[0]}")
    if cam < 0:
        raise SceneError("model has no camera robot/cam_front; is the robot included?")
    return data.cam_xpos[cam].copy()


def object_visible(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scene_meta_object: SceneObject,
    geom_ids_of_object: ArrayLike,
    camera_xyz: ArrayLike,
    vertical_fov: float = 90.0,
    max_distance: float | None = None,
) -> bool:
    """True when a ray from ``camera_xyz`` (metres) to a sample point of the object's box
    first hits one of ``geom_ids_of_object``, with elevation within +-vertical_fov/2
    degrees and (if given) within ``max_distance`` metres. The ``robot`` body's geoms are
    ignored (``mj_ray`` excludes one body; the robot is a single body)."""
    own = np.asarray(geom_ids_of_object, dtype=np.int32)
    if own.size == 0:
        return False
    cam = np.asarray(camera_xyz, dtype=np.float64).reshape(3)
    exclude = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot")  # -1: none
    half_fov = math.radians(vertical_fov) / 2.0
    hit = np.zeros(1, dtype=np.int32)
    for point in box_sample_points(scene_meta_object):
        vec = point - cam
        horizontal = math.hypot(vec[0], vec[1])
        if abs(math.atan2(vec[2], horizontal)) > half_fov:
            continue
        dist = mujoco.mj_ray(model, data, cam, vec, None, 1, exclude, hit)
        if dist < 0:
            continue
        if max_distance is not None and dist * np.linalg.norm(vec) > max_distance:
            continue
        if np.isin(hit[0], own):
            return True
    return False


def visible_objects(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    meta: SceneMeta,
    camera_xyz: ArrayLike,
    vertical_fov: float = 90.0,
    max_distance: float | None = None,
) -> list[str]:
    """Ids of the scene.json objects visible from ``camera_xyz``, in scene order."""
    ids = geom_ids_by_label(model)
    empty = np.zeros(0, dtype=np.int32)
    return [
        obj.id
        for obj in meta.objects
        if object_visible(
            model, data, obj, ids.get(obj.id, empty), camera_xyz, vertical_fov, max_distance
        )
    ]
