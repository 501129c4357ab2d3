"""Where grounding data's cameras stand: uniform over the navigable cells, near the
starts and goals of a scene's episodes, and at the doors between rooms, turned so that one
camera looks through the doorway (the next room seen from this one: what "enter the
kitchen" needs). Scene ``k`` draws its poses from ``PCG64([seed, k])``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from clipnav.sim.scene import SceneMeta
from clipnav.tools.grounding.config import DataConfig


def episode_points(directory: Path, episodes: Path | None = None) -> np.ndarray:
    """(K, 2) episode start and goal points of a scene directory, metres (empty if none):
    from ``episodes`` (a benchmark's file for the scene) or the scene's episodes.json."""
    path = episodes if episodes is not None else directory / "episodes.json"
    if not path.is_file():
        return np.zeros((0, 2))
    from clipnav.tools.episodes.episode import load_episodes

    pts = []
    for ep in load_episodes(path):
        pts.append((ep.start.x, ep.start.y))
        if ep.goal.point is not None:
            pts.append(ep.goal.point)
    return np.asarray(pts, dtype=np.float64).reshape(-1, 2)


DOOR_RANGE = (0.3, 1.5)
"""Door poses stand this far from the doorway's centre (metres), on either side. Facing
the doorway, a camera within about a metre of it sees the next room's floor and ceiling
cover 15 % of the view (the share at which the ground truth counts a room seen through a
door as shown); from 2 m about 3 %."""
DOOR_YAW_SD = 0.15
"""Spread (radians, normal) of the facing camera's yaw about the doorway's direction."""


def sample_poses(
    free: np.ndarray,
    anchors: np.ndarray,
    count: int,
    share: float,
    rng: np.random.Generator,
    doors: np.ndarray | None = None,
    door_share: float = 0.0,
) -> np.ndarray:
    """(count, 3) poses (x, y, yaw): ``share`` of them at free cells within 1 m of an
    anchor (when there are anchors), ``door_share`` at door poses (:func:`door_poses`,
    when there are ``doors``), the rest uniform over ``free`` (K, 2) cells, yaw uniform."""
    n_near = round(count * share) if len(anchors) else 0
    n_door = round(count * door_share) if doors is not None and len(doors) else 0
    n_near = min(n_near, count - n_door)
    idx = list(rng.integers(0, len(free), count - n_near - n_door))
    for _ in range(n_near):
        a = anchors[int(rng.integers(len(anchors)))]
        near = np.flatnonzero(np.linalg.norm(free - a, axis=1) <= 1.0)
        idx.append(
            int(near[int(rng.integers(len(near)))]) if len(near) else int(rng.integers(len(free)))
        )
    xy = free[np.asarray(idx, dtype=np.int64)].reshape(-1, 2)
    yaw = rng.uniform(-math.pi, math.pi, len(xy))
    poses = np.column_stack([xy, yaw])
    if n_door and doors is not None:
        poses = np.concatenate([poses, door_poses(free, doors, n_door, rng)])
    return poses


def door_poses(
    free: np.ndarray, doors: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """(count, 3) poses at free cells ``DOOR_RANGE`` from a random door of ``doors`` ((D, 2)
    doorway centres, metres), the base turned so that one camera, drawn at random, looks at
    the doorway (yaw spread ``DOOR_YAW_SD``)."""
    from clipnav.sim.robot import CAMERA_YAW_OFFSETS

    out = np.empty((count, 3))
    lo, hi = DOOR_RANGE
    for k in range(count):
        door = doors[int(rng.integers(len(doors)))]
        d = np.linalg.norm(free - door, axis=1)
        near = np.flatnonzero((d >= lo) & (d <= hi))
        cell = near[int(rng.integers(len(near)))] if len(near) else int(rng.integers(len(free)))
        x, y = free[cell]
        facing = math.atan2(door[1] - y, door[0] - x)
        offset = CAMERA_YAW_OFFSETS[int(rng.integers(len(CAMERA_YAW_OFFSETS)))]
        yaw = facing - offset + float(rng.normal(0.0, DOOR_YAW_SD))
        out[k] = (x, y, math.atan2(math.sin(yaw), math.cos(yaw)))
    return out


def interior_doors(meta: SceneMeta) -> np.ndarray:
    """(D, 2) centres of the doors between two rooms (not the front door), metres."""
    pts = [d.position for d in meta.doors if None not in d.rooms]
    return np.asarray(pts, dtype=np.float64).reshape(-1, 2)


def scene_poses(
    directory: Path,
    meta: SceneMeta,
    free: np.ndarray,
    config: DataConfig,
    index: int,
    door_share: float,
    episodes: Path | None = None,
) -> np.ndarray:
    """(poses_per_scene, 3) poses of the ``index``-th scene of a data run (directory: its
    scene directory, for episodes, or ``episodes`` the file to read them from; free: (K, 2)
    navigable cells, metres)."""
    rng = np.random.Generator(np.random.PCG64([config.seed, index]))
    return sample_poses(
        free,
        episode_points(directory, episodes),
        config.poses_per_scene,
        config.episode_share,
        rng,
        interior_doors(meta),
        door_share,
    )
