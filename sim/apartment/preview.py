"""Look at a generated apartment: robot poses inside rooms, four-camera strips, wide views.

``python -m sim.apartment --seed 7 --style B --out DIR --views VIEWS_DIR`` generates an
apartment, renders every room and prints timings. :func:`render_views` imports mujoco:
call ``sim.gl.configure()`` first (the CLI and the test suite do).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from clipnav.sim.geometry import Pose2D
from clipnav.sim.scene import Room, SceneMeta

FLOOR_BAND = 0.4
"""Metres: objects whose box starts below this height block the robot's base."""


def polygon_mask(poly: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon for a grid: (len(xs), len(ys)) bool, ``poly`` (N, 2)."""
    px, py = np.meshgrid(xs, ys, indexing="ij")
    inside = np.zeros(px.shape, dtype=bool)
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        if y0 == y1:
            continue
        crosses = (y0 > py) != (y1 > py)
        x_cross = (x1 - x0) * (py - y0) / (y1 - y0) + x0
        inside ^= crosses & (px < x_cross)
    return inside


def box_distance(
    px: np.ndarray, py: np.ndarray, obj_pos: tuple, size: tuple, yaw: float
) -> np.ndarray:
    """Distance (metres) from grid points to an object's footprint box (0 inside)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - obj_pos[0], py - obj_pos[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    ex = np.maximum(np.abs(lx) - size[0] / 2, 0.0)
    ey = np.maximum(np.abs(ly) - size[1] / 2, 0.0)
    return np.hypot(ex, ey)


def free_spot(meta: SceneMeta, room: Room, res: float = 0.05) -> tuple[Pose2D, float]:
    """The point of ``room`` farthest from its walls and floor-standing objects, facing the
    room's biggest object; returns (pose, clearance in metres)."""
    poly = room.polygon_array
    xs = np.arange(poly[:, 0].min() + res / 2, poly[:, 0].max(), res)
    ys = np.arange(poly[:, 1].min() + res / 2, poly[:, 1].max(), res)
    inside = polygon_mask(poly, xs, ys)
    px, py = np.meshgrid(xs, ys, indexing="ij")
    clear = np.full(px.shape, np.inf)
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        ab = b - a
        t = np.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / float(ab @ ab), 0.0, 1.0)
        clear = np.minimum(clear, np.hypot(px - a[0] - t * ab[0], py - a[1] - t * ab[1]))
    objects = [o for o in meta.objects if o.position[2] - o.size[2] / 2 < FLOOR_BAND]
    for o in objects:
        if o.category != "rug":
            clear = np.minimum(clear, box_distance(px, py, o.position, o.size, o.yaw))
    clear[~inside] = -1.0
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(clear)), clear.shape))
    x, y = float(xs[i]), float(ys[j])
    mine = [o for o in meta.objects if o.room_id == room.id and o.category != "rug"]
    target = (
        max(mine, key=lambda o: o.size[0] * o.size[1] * o.size[2]).position if mine else (x + 1, y)
    )
    return Pose2D(x, y, math.atan2(target[1] - y, target[0] - x)), float(clear[i, j])


def entry_poses(meta: SceneMeta, room: Room, depth: float = 0.5) -> list[Pose2D]:
    """Poses ``depth`` metres inside each door of ``room``, facing into the room (what the
    robot sees on entering: from 1.3 m with a 90 degree view the floor shows from 1.3 m on)."""
    poly = room.polygon_array
    out = []
    for d in meta.doors:
        if room.id not in d.rooms:
            continue
        p = np.asarray(d.position, dtype=np.float64)
        for normal in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)):
            q = p + depth * np.asarray(normal)
            if polygon_mask(poly, q[:1], q[1:])[0, 0]:
                out.append(Pose2D(float(q[0]), float(q[1]), math.atan2(normal[1], normal[0])))
                break
    return out


def render_views(scene_dir: Path, out_dir: Path, wide: bool = True) -> dict[str, float]:
    """Save ``<room>_4view.png`` (the robot's four cameras side by side, front/left/back/
    right) and optionally ``<room>_wide.png`` (640x480, decoration shown) for every room.
    Returns the median milliseconds of a fast four-camera render per room."""
    import mujoco
    from clipnav.sim.gl import ensure_offscreen
    from clipnav.sim.render import CameraRig, RenderConfig
    from clipnav.sim.scene import load_scene
    from PIL import Image

    scene = load_scene(scene_dir)
    model, meta = scene.model, scene.meta
    data = mujoco.MjData(model)
    out_dir.mkdir(parents=True, exist_ok=True)
    adr = [model.joint(f"robot/{j}").qposadr[0] for j in ("x", "y", "yaw")]
    timings: dict[str, float] = {}
    ensure_offscreen()  # before the first renderer
    wide_r = mujoco.Renderer(model, 480, 640) if wide else None
    option = mujoco.MjvOption()
    option.geomgroup[3] = 1
    with CameraRig(model, scene.robot, RenderConfig(fast=True)) as rig:
        for room in meta.rooms:
            pose, _ = free_spot(meta, room)
            data.qpos[adr] = (pose.x, pose.y, pose.yaw)
            mujoco.mj_forward(model, data)
            rig.render(data)
            times = []
            for _ in range(5):
                t0 = time.perf_counter()
                views = rig.render(data)
                times.append((time.perf_counter() - t0) * 1000)
            timings[room.id] = float(np.median(times))
            stem = f"{meta.name}_{room.id}_{room.type.replace(' ', '_')}"
            Image.fromarray(np.concatenate(list(views.rgb), axis=1)).save(
                out_dir / f"{stem}_4view.png"
            )
            if wide_r is not None:
                cam = mujoco.MjvCamera()
                cam.lookat[:] = (
                    pose.x + 2 * math.cos(pose.yaw),
                    pose.y + 2 * math.sin(pose.yaw),
                    1.0,
                )
                cam.distance, cam.azimuth, cam.elevation = 1.85, math.degrees(pose.yaw), -10.0
                wide_r.update_scene(data, cam, option)
                Image.fromarray(wide_r.render()).save(out_dir / f"{stem}_wide.png")
    if wide_r is not None:
        wide_r.close()
    return timings
