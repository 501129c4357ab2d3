"""What a recording logs once per episode (``static=True``): the compiled scene's geoms
as Rerun shapes and meshes, the robot's body and cameras, the top-down map, the goal and
the reference path."""

from __future__ import annotations

import math
from collections.abc import Sequence
from io import BytesIO
from typing import Any

import mujoco
import numpy as np
import rerun as rr
from clipnav.sim.navmap import NavMap
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.scene import Scene
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.viz.blueprint import GOAL, MAP_FREE, MAP_NAVIGABLE, MAP_OCCUPIED, REFERENCE
from PIL import Image

GEOM_GROUPS = {0: "structure", 1: "furniture", 3: "decor"}
"""Geom group -> entity under ``world/scene`` (group 2 is the robot, logged apart)."""

MESH_TRIANGLE_BUDGET = 60_000
"""Scene meshes are logged up to this many triangles in all, the rest as bounding boxes."""


class MapFrame:
    """World metres -> map-image pixels: u = column, v = rows from the top (+y is up)."""

    def __init__(self, navmap: NavMap) -> None:
        self.navmap = navmap
        self.origin = np.asarray(navmap.origin, dtype=np.float64)  # (2,) metres
        self.resolution = float(navmap.resolution)  # metres per pixel
        self.height = int(navmap.occupancy.shape[0])

    def pixels(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) metres -> (N, 2) float32 pixels."""
        uv = (np.asarray(xy, dtype=np.float64).reshape(-1, 2) - self.origin) / self.resolution
        uv[:, 1] = self.height - uv[:, 1]
        return uv.astype(np.float32)

    def png(self) -> bytes:
        """Occupied cells dark, navigable light, other free cells (too close, cut off) grey."""
        rgb = np.empty((*self.navmap.occupancy.shape, 3), dtype=np.uint8)  # (H, W, 3)
        rgb[:] = MAP_FREE
        rgb[np.asarray(self.navmap.navigable, dtype=bool)] = MAP_NAVIGABLE
        rgb[np.asarray(self.navmap.occupancy, dtype=bool)] = MAP_OCCUPIED
        out = BytesIO()
        Image.fromarray(rgb[::-1]).save(out, format="PNG", optimize=True)
        return out.getvalue()


def log_map(rec: rr.RecordingStream, frame: MapFrame, scene: Scene, episode: Episode) -> None:
    image = rr.EncodedImage(contents=frame.png(), media_type="image/png", draw_order=-10.0)
    rec.log("map/occupancy", image, static=True)
    if scene.meta.rooms:
        centres = frame.pixels(np.array([r.centroid for r in scene.meta.rooms]))
        rooms = rr.Points2D(centres, labels=[r.name for r in scene.meta.rooms], radii=0.5)
        rec.log("map/rooms", rooms, static=True)
    ref = episode.reference_array
    if len(ref) > 1:
        strip = rr.LineStrips2D([frame.pixels(ref)], colors=[REFERENCE])
        rec.log("map/reference", strip, static=True)
    goal = frame.pixels(np.asarray(episode.goal.point))
    label = [episode.goal.category or "goal"]
    rec.log("map/goal", rr.Points2D(goal, colors=[GOAL], radii=4.0, labels=label), static=True)


def log_world(rec: rr.RecordingStream, scene: Scene, episode: Episode) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for path, archetype in scene_geometry(scene):
        rec.log(path, archetype, static=True)
    objects = scene.meta.objects
    if objects:
        boxes = rr.Boxes3D(
            centers=[o.position for o in objects],
            sizes=[o.size for o in objects],
            quaternions=[yaw_quat(o.yaw) for o in objects],
            labels=[o.category for o in objects],
            colors=[(200, 200, 200, 80)],
            show_labels=False,
        )
        rec.log("world/objects", boxes, static=True)
    g = episode.goal
    if g.object_id is not None:  # R2R-CE goals are a point only
        box = rr.Boxes3D(
            centers=[g.position], sizes=[g.size], quaternions=[yaw_quat(g.yaw)],
            colors=[GOAL], radii=0.015, labels=[g.category or g.object_id],
        )  # fmt: skip
        rec.log("world/goal", box, static=True)
    point = rr.Points3D(lift(np.asarray(g.point), 0.05), colors=[GOAL], radii=0.1)
    rec.log("world/goal/point", point, static=True)
    ref = episode.reference_array
    if len(ref) > 1:
        strip = rr.LineStrips3D([lift(ref, 0.03)], colors=[REFERENCE], radii=0.02)
        rec.log("world/reference", strip, static=True)


def log_robot(rec: rr.RecordingStream, model: mujoco.MjModel, w: int, h: int) -> None:
    """The robot's geoms in its body frame; each camera's mount and a pinhole for
    ``w`` x ``h`` pixel images."""
    body = model.body("robot").id
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    for path, archetype in _shapes(
        model, geoms, model.geom_pos, model.geom_quat, "world/robot/body"
    ):
        rec.log(path, archetype, static=True)
    for name in CAMERA_NAMES:
        cam = model.camera(f"robot/cam_{name}")
        focal = (h / 2.0) / math.tan(math.radians(float(cam.fovy[0])) / 2.0)  # pixels
        qw, qx, qy, qz = (float(v) for v in cam.quat)
        path = f"world/robot/cam_{name}"
        mount = rr.Transform3D(translation=cam.pos, quaternion=rr.Quaternion(xyzw=[qx, qy, qz, qw]))
        rec.log(path, mount, static=True)
        # MuJoCo cameras look down -z with +y up: RUB. Pixel resolution and focal length
        # rather than fov_y + aspect_ratio, which gives a 1 px high image plane that does
        # not match the logged images.
        pinhole = rr.Pinhole(
            resolution=[w, h], focal_length=focal, camera_xyz=rr.ViewCoordinates.RUB,
            image_plane_distance=0.3,
        )  # fmt: skip
        rec.log(path, pinhole, static=True)


def scene_geometry(scene: Scene) -> list[tuple[str, Any]]:
    """(entity path, archetype) for every visible non-robot geom at ``qpos0``, under
    ``world/scene/<group>``; geoms named ``*/ceiling*`` go to ``world/scene/ceiling``."""
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    quats = np.empty((model.ngeom, 4))  # wxyz
    for g in range(model.ngeom):
        mujoco.mju_mat2Quat(quats[g], data.geom_xmat[g])
    categories = {o.id: o.category for o in scene.meta.objects}
    labels: dict[int, str] = {}
    groups: dict[str, list[int]] = {}
    for g in range(model.ngeom):
        name = model.geom(g).name
        group = int(model.geom_group[g])
        if name.startswith("robot/") or group == 2 or model.geom_rgba[g][3] == 0:
            continue
        labels[g] = categories.get(name.split("/", 1)[0], name or f"geom {g}")
        key = "ceiling" if "/ceiling" in name else GEOM_GROUPS.get(group, f"group_{group}")
        groups.setdefault(key, []).append(g)
    budget = [MESH_TRIANGLE_BUDGET]
    out: list[tuple[str, Any]] = []
    for key, ids in groups.items():
        out += _shapes(model, ids, data.geom_xpos, quats, f"world/scene/{key}", labels, budget)
    return out


def _shapes(
    model: mujoco.MjModel,
    ids: Sequence[int],
    pos: np.ndarray,
    quat_wxyz: np.ndarray,
    prefix: str,
    labels: dict[int, str] | None = None,
    budget: list[int] | None = None,
) -> list[tuple[str, Any]]:
    """One archetype per primitive kind of the geoms ``ids``, at ``prefix/<kind>``.

    pos (ngeom, 3) metres and quat_wxyz (ngeom, 4) are in the frame of ``prefix``'s
    parent. budget: mesh triangles left (shared between calls); meshes past it are logged
    as their bounding boxes.
    """
    by_kind: dict[str, list[int]] = {}
    for g in ids:
        by_kind.setdefault(_kind(model, g, budget), []).append(g)
    out: list[tuple[str, Any]] = []
    for kind, gs in by_kind.items():
        size, p, q = model.geom_size[gs], pos[gs], quat_wxyz[gs][:, [1, 2, 3, 0]]  # q: xyzw
        style: dict[str, Any] = {"colors": [_geom_color(model, g) for g in gs]}
        if labels is not None:
            style["labels"] = [labels[g] for g in gs]
        solid = {"quaternions": q, "fill_mode": "solid", **style}
        path = f"{prefix}/{kind}"
        if kind in ("box", "plane"):  # finite planes as 2 mm thick boxes
            half = size if kind == "box" else np.column_stack([size[:, :2], np.full(len(gs), 1e-3)])
            out.append((path, rr.Boxes3D(centers=p, half_sizes=half, **solid)))
        elif kind == "cylinder":
            cyl = rr.Cylinders3D(centers=p, radii=size[:, 0], lengths=2 * size[:, 1], **solid)
            out.append((path, cyl))
        elif kind in ("sphere", "ellipsoid"):
            half = np.repeat(size[:, :1], 3, axis=1) if kind == "sphere" else size
            out.append((path, rr.Ellipsoids3D(centers=p, half_sizes=half, **solid)))
        elif kind == "capsule":  # rerun's capsules run from their origin along +z
            ends = np.empty_like(p)
            for i, g in enumerate(gs):
                mujoco.mju_rotVecQuat(ends[i], np.array([0.0, 0.0, size[i, 1]]), quat_wxyz[g])
            caps = rr.Capsules3D(
                translations=p - ends, radii=size[:, 0], lengths=2 * size[:, 1], quaternions=q,
                **style,
            )  # fmt: skip
            out.append((path, caps))
        elif kind == "mesh":
            for g in gs:
                verts, faces = _mesh_vertices(model, g, pos[g], quat_wxyz[g])
                mesh = rr.Mesh3D(
                    vertex_positions=verts, triangle_indices=faces,
                    albedo_factor=_geom_color(model, g),
                )  # fmt: skip
                out.append((f"{path}/{g}", mesh))
        elif kind == "mesh_bounds":
            corners = [_mesh_vertices(model, g, pos[g], quat_wxyz[g])[0] for g in gs]
            lo = np.array([v.min(axis=0) for v in corners])
            hi = np.array([v.max(axis=0) for v in corners])
            out.append((path, rr.Boxes3D(mins=lo, sizes=hi - lo, **style)))
    return out


_PRIMITIVES = {
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
}


def _kind(model: mujoco.MjModel, g: int, budget: list[int] | None) -> str:
    """The batch a geom joins; ``skip`` for infinite planes, height fields and SDFs."""
    gt = int(model.geom_type[g])
    if gt in _PRIMITIVES:
        return _PRIMITIVES[gt]
    if gt == mujoco.mjtGeom.mjGEOM_PLANE:
        return "plane" if min(model.geom_size[g][:2]) > 0 else "skip"
    if gt == mujoco.mjtGeom.mjGEOM_MESH:
        faces = int(model.mesh_facenum[model.geom_dataid[g]])
        if budget is None:
            return "mesh"
        if faces <= budget[0]:
            budget[0] -= faces
            return "mesh"
        return "mesh_bounds"
    return "skip"


def _mesh_vertices(
    model: mujoco.MjModel, g: int, pos: np.ndarray, quat_wxyz: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float32 metres in the parent frame, faces (F, 3) int32."""
    m = int(model.geom_dataid[g])
    va, vn = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    fa, fn = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat_wxyz, dtype=np.float64))
    verts = model.mesh_vert[va : va + vn] @ rot.reshape(3, 3).T + pos
    return verts.astype(np.float32), model.mesh_face[fa : fa + fn]


def _geom_color(model: mujoco.MjModel, g: int) -> tuple[int, int, int, int]:
    """RGBA uint8: the material colour times its texture's mean colour, else the geom's."""
    rgba = np.array(model.geom_rgba[g], dtype=np.float64)
    mat = int(model.geom_matid[g])
    if mat >= 0:
        rgba = np.array(model.mat_rgba[mat], dtype=np.float64)
        tex = int(model.mat_texid[mat][int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
        if tex >= 0:
            adr, nc = int(model.tex_adr[tex]), int(model.tex_nchannel[tex])
            count = int(model.tex_width[tex]) * int(model.tex_height[tex]) * nc
            texels = model.tex_data[adr : adr + count].reshape(-1, nc)[:, :3]
            rgba[:3] *= texels.mean(axis=0) / 255.0
    r, gr, b, a = (round(255 * float(np.clip(v, 0.0, 1.0))) for v in rgba)
    return (r, gr, b, a)


def yaw_quat(yaw: float) -> list[float]:
    """Rotation by ``yaw`` radians about +z, as xyzw (rerun's order)."""
    return [0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


def lift(xy: np.ndarray, z: float) -> np.ndarray:
    """(N, 2) metres -> (N, 3) at height ``z`` metres."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([xy, np.full(len(xy), z)])
