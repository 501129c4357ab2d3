"""Occupancy grid from the compiled scene geometry (before inflation by the robot radius).

Occupancy is computed from the geoms of a compiled ``MjModel`` alone (no generator
bookkeeping), so the same code serves procedural apartments and imported scan meshes:

1. every geom except the robot's subtree, planes and height fields is turned into world
   geometry (primitives as circumscribing polytopes, analytic or via trimesh; meshes from
   ``model.mesh_vert`` / ``mesh_face`` posed by ``geom_xpos`` / ``geom_xmat``);
2. each is clipped to the height band ``floor_height + band`` and projected to XY;
   convex shapes (primitives, and colliding meshes, which MuJoCo collides as their convex
   hull) are rasterised as the filled hull of the clipped solid, visual-only meshes
   triangle by triangle with their outlines, so vertical wall triangles count.

Inflation, connected components and paths live in :mod:`sim.navmap`.

Cell ``(row, col)`` covers ``[x0 + col*res, x0 + (col+1)*res) x [y0 + row*res, ...)``;
rows grow with +y, so plot with ``imshow(..., origin="lower", extent=...)``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import mujoco
import numpy as np
import trimesh
from clipnav.sim.errors import ConfigError, NavMapError
from PIL import Image, ImageDraw

NAVMAP_FORMAT_VERSION = 1
"""Bumped whenever the occupancy algorithm changes, so old caches read as stale."""

_INSET = 1e-4
"""Polygons are shrunk by this many cells so faces lying exactly on a cell boundary do
not spill into the neighbouring cell (PIL and ``floor`` both take the upper cell)."""

Bounds = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class NavMapConfig:
    """Occupancy grid parameters.

    resolution: cell size, metres. robot_radius: obstacles are inflated by it, metres.
    band: (low, high) heights above ``floor_height`` that block the robot, metres; geoms
    wholly below (rugs) or above (ceilings, lamps) do not block. floor_height: metres.
    """

    resolution: float = 0.05
    robot_radius: float = 0.2
    band: tuple[float, float] = (0.05, 1.45)
    floor_height: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and 0.005 <= self.resolution <= 1.0):
            raise ConfigError(f"resolution must be in [0.005, 1.0] m, got {self.resolution!r}")
        if not (math.isfinite(self.robot_radius) and 0.0 <= self.robot_radius <= 5.0):
            raise ConfigError(f"robot_radius must be in [0, 5] m, got {self.robot_radius!r}")
        if len(self.band) != 2 or not all(math.isfinite(b) for b in self.band):
            raise ConfigError(f"band must be (low, high) in metres, got {self.band!r}")
        if not self.band[0] < self.band[1]:
            raise ConfigError(f"band low must be below band high, got {self.band!r}")
        if not math.isfinite(self.floor_height):
            raise ConfigError(f"floor_height must be finite, got {self.floor_height!r}")


# ----------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class _Shape:
    """One geom in world coordinates: vertices (N, 3) metres and either edges (E, 2)
    of a convex solid (``triangles is None``) or triangles (T, 3) of a surface."""

    geom_id: int
    vertices: np.ndarray
    edges: np.ndarray | None
    triangles: np.ndarray | None


@lru_cache(maxsize=1)
def _unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    """Icosphere scaled to *circumscribe* the unit sphere (its faces touch radius 1)."""
    mesh = trimesh.creation.icosphere(subdivisions=2)
    inradius = float(np.min(np.einsum("ij,ij->i", mesh.face_normals, mesh.triangles_center)))
    return np.asarray(mesh.vertices) / inradius, np.asarray(mesh.edges_unique)


@lru_cache(maxsize=1)
def _unit_cylinder() -> tuple[np.ndarray, np.ndarray]:
    """32-gon prism circumscribing the cylinder of radius 1, z in [-1, 1]."""
    sections = 32
    mesh = trimesh.creation.cylinder(
        radius=1.0 / math.cos(math.pi / sections), height=2.0, sections=sections
    )
    return np.asarray(mesh.vertices), np.asarray(mesh.edges_unique)


_BOX_CORNERS = np.array(
    [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64
)
_BOX_EDGES = np.array(
    [[i, j] for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
)


def _local_convex(geom_type: int, size: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (N, 3) and edges (E, 2) of a convex primitive in its geom frame."""
    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_BOX:
        return _BOX_CORNERS * size, _BOX_EDGES
    if geom_type == t.mjGEOM_SPHERE:
        v, e = _unit_sphere()
        return v * size[0], e
    if geom_type == t.mjGEOM_ELLIPSOID:
        v, e = _unit_sphere()
        return v * size, e
    if geom_type == t.mjGEOM_CYLINDER:
        v, e = _unit_cylinder()
        return v * np.array([size[0], size[0], size[1]]), e
    if geom_type == t.mjGEOM_CAPSULE:
        # Hull of two spheres +-half along z: both spheres' edges plus the segments
        # joining each vertex to its copy (extra interior edges are harmless).
        v, e = _unit_sphere()
        n = len(v)
        verts = np.concatenate([v * size[0] + [0, 0, size[1]], v * size[0] - [0, 0, size[1]]])
        joins = np.stack([np.arange(n), np.arange(n) + n], axis=1)
        return verts, np.concatenate([e, e + n, joins])
    return None


def _robot_bodies(model: mujoco.MjModel, exclude_body: str | None) -> np.ndarray:
    """(nbody,) bool: bodies in the subtree of ``exclude_body``."""
    mask = np.zeros(model.nbody, dtype=bool)
    if exclude_body is None:
        return mask
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, exclude_body)
    if root < 0:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(model.nbody)]
        raise NavMapError(f"no body {exclude_body!r} to exclude; bodies: {names}")
    for b in range(model.nbody):
        node = b
        while node > 0 and node != root:
            node = int(model.body_parentid[node])
        mask[b] = node == root
    return mask


def _scene_shapes(model: mujoco.MjModel, exclude_body: str | None) -> list[_Shape]:
    """World-frame shapes of every occupancy-relevant geom at the model's ``qpos0``."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    robot = _robot_bodies(model, exclude_body)
    t = mujoco.mjtGeom
    shapes: list[_Shape] = []
    for g in range(model.ngeom):
        gtype = int(model.geom_type[g])
        if robot[model.geom_bodyid[g]] or gtype in (t.mjGEOM_PLANE, t.mjGEOM_HFIELD):
            continue
        pos, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
        if gtype == t.mjGEOM_MESH:
            m = int(model.geom_dataid[g])
            va, vn = model.mesh_vertadr[m], model.mesh_vertnum[m]
            fa, fn = model.mesh_faceadr[m], model.mesh_facenum[m]
            verts = model.mesh_vert[va : va + vn].astype(np.float64) @ rot.T + pos
            faces = model.mesh_face[fa : fa + fn].astype(np.int64)
            if model.geom_contype[g] or model.geom_conaffinity[g]:
                # Colliding meshes collide as their convex hull: rasterise that.
                edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
                shapes.append(_Shape(g, verts, edges, None))
            else:
                shapes.append(_Shape(g, verts, None, faces))
            continue
        local = _local_convex(gtype, model.geom_size[g])
        if local is None:
            continue  # SDF and other exotic types carry no triangle geometry
        shapes.append(_Shape(g, local[0] @ rot.T + pos, local[1], None))
    return shapes


def _plane_extents(model: mujoco.MjModel) -> list[np.ndarray]:
    """XY corner points (4, 2) of planes with a finite size (they widen the map bounds)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    out = []
    for g in np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE):
        sx, sy = model.geom_size[g][:2]
        if sx > 0 and sy > 0:
            corners = _BOX_CORNERS[::2] * [sx, sy, 0.0]
            out.append((corners @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])[:, :2])
    return out


def _clip_convex(verts: np.ndarray, edges: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """XY points (K, 2) whose hull is the projection of a convex solid cut to z in [lo, hi].

    The cut solid's vertices are the solid's vertices inside the slab plus the points
    where its edges cross ``z = lo`` and ``z = hi``.
    """
    z = verts[:, 2]
    pts = [verts[(z >= lo) & (z <= hi), :2]]
    p, q = verts[edges[:, 0]], verts[edges[:, 1]]
    for c in (lo, hi):
        dp, dq = p[:, 2] - c, q[:, 2] - c
        cross = dp * dq < 0
        s = (dp[cross] / (dp[cross] - dq[cross]))[:, None]
        pts.append(p[cross, :2] + s * (q[cross, :2] - p[cross, :2]))
    return np.concatenate(pts)


def _clip_triangles(tris: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Cut (T, 3, 3) triangles to z in [lo, hi]: XY points (T, 9, 2) and a (T, 9) mask.

    Each triangle's valid points are the vertices of its cut polygon (in no order).
    """
    z = tris[:, :, 2]
    pts = [tris[:, :, :2]]
    valid = [(z >= lo) & (z <= hi)]
    p, q = tris, np.roll(tris, -1, axis=1)
    for c in (lo, hi):
        dp, dq = p[:, :, 2] - c, q[:, :, 2] - c
        cross = dp * dq < 0
        s = np.where(cross, dp / np.where(cross, dp - dq, 1.0), 0.0)[..., None]
        pts.append(p[:, :, :2] + s * (q[:, :, :2] - p[:, :, :2]))
        valid.append(cross)
    return np.concatenate(pts, axis=1), np.concatenate(valid, axis=1)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of 2D points, counter-clockwise (Andrew's monotone chain)."""
    pts = np.unique(points, axis=0)
    if len(pts) <= 2:
        return pts

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 1e-15:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


class _Raster:
    """Conservative rasteriser into an (H, W) bool grid: PIL fills polygon interiors,
    densely sampled edges mark every cell a boundary passes through (PIL's own outlines
    skip cells on diagonals)."""

    def __init__(self, shape: tuple[int, int], origin: np.ndarray, resolution: float) -> None:
        self.shape = shape
        self.origin = origin
        self.res = resolution
        self.image = Image.new("1", (shape[1], shape[0]), 0)
        self.draw = ImageDraw.Draw(self.image)
        self.edges: list[np.ndarray] = []

    def to_cells(self, xy: np.ndarray) -> np.ndarray:
        return (xy - self.origin) / self.res

    def polygon(self, uv: np.ndarray) -> None:
        """Add a polygon (K, 2) in cell units, vertices in order."""
        uv = uv - _INSET * np.sign(uv - uv.mean(axis=0))
        if len(uv) >= 3:
            self.draw.polygon([(float(u), float(v)) for u, v in uv], fill=1)
        self.edges.append(np.stack([uv, np.roll(uv, -1, axis=0)], axis=1))

    def finish(self) -> np.ndarray:
        grid = np.array(self.image, dtype=bool)
        if self.edges:
            seg = np.concatenate(self.edges)  # [E, 2 (start, end), 2 (u, v)]
            a, b = seg[:, 0], seg[:, 1]
            counts = np.ceil(np.linalg.norm(b - a, axis=1) * 3.0).astype(np.int64) + 1
            which = np.repeat(np.arange(len(seg)), counts)
            first = np.repeat(np.cumsum(counts) - counts, counts)
            s = ((np.arange(len(which)) - first) / np.maximum(counts[which] - 1, 1))[:, None]
            uv = np.floor(a[which] + s * (b[which] - a[which])).astype(np.int64)
            ok = (uv[:, 0] >= 0) & (uv[:, 0] < self.shape[1])
            ok &= (uv[:, 1] >= 0) & (uv[:, 1] < self.shape[0])
            grid[uv[ok, 1], uv[ok, 0]] = True
        return grid


def _rasterise(shapes: list[_Shape], raster: _Raster, lo: float, hi: float) -> None:
    for shape in shapes:
        z = shape.vertices[:, 2]
        if not (z.max() > lo and z.min() < hi):
            continue  # wholly below (rugs, floors) or above (ceilings, lamps) the band
        if shape.triangles is None:
            assert shape.edges is not None
            pts = _clip_convex(shape.vertices, shape.edges, lo, hi)
            if len(pts):
                raster.polygon(_hull(raster.to_cells(pts)))
            continue
        tris = shape.vertices[shape.triangles]
        tz = tris[:, :, 2]
        tris = tris[(tz.max(axis=1) > lo) & (tz.min(axis=1) < hi)]
        if not len(tris):
            continue
        pts, valid = _clip_triangles(tris, lo, hi)
        uv = raster.to_cells(pts)
        centre = (uv * valid[..., None]).sum(axis=1) / valid.sum(axis=1)[:, None]
        angle = np.arctan2(uv[..., 1] - centre[:, None, 1], uv[..., 0] - centre[:, None, 0])
        order = np.argsort(np.where(valid, angle, np.inf), axis=1)
        uv = np.take_along_axis(uv, order[..., None], axis=1)
        for poly, k in zip(uv, valid.sum(axis=1), strict=True):
            raster.polygon(poly[:k])


def _fingerprint(
    model: mujoco.MjModel, shapes: list[_Shape], config: NavMapConfig, bounds: Bounds | None
) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([NAVMAP_FORMAT_VERSION, asdict(config), bounds]).encode())
    for plane in _plane_extents(model):
        h.update(plane.tobytes())
    for s in shapes:
        h.update(np.asarray([s.geom_id, model.geom_type[s.geom_id]], np.int64).tobytes())
        h.update(np.ascontiguousarray(s.vertices).tobytes())
        h.update(b"tri" if s.triangles is not None else b"hull")
        if s.triangles is not None:
            h.update(np.ascontiguousarray(s.triangles).tobytes())
    return h.hexdigest()


def model_fingerprint(
    model: mujoco.MjModel,
    config: NavMapConfig,
    exclude_body: str | None = "robot",
    bounds: Bounds | None = None,
) -> str:
    """SHA-256 (hex) of everything the occupancy depends on: the world geometry of the
    non-robot geoms at ``qpos0``, their collision flags, the config and the algorithm."""
    return _fingerprint(model, _scene_shapes(model, exclude_body), config, bounds)


# ----------------------------------------------------------------------------- the grid

_MAX_CELLS = 25_000_000
"""Refuse grids larger than this (e.g. a huge ground plane at 5 cm): pass ``bounds``."""


@dataclass(frozen=True)
class OccupancyGrid:
    """Raw occupancy of a compiled model, not inflated.

    occupied: (H, W) bool, cells touched by geometry in the height band; rows grow with
    +y, columns with +x. origin: (2,) float64 metres, the (x, y) corner of cell (0, 0).
    resolution: cell size, metres. fingerprint: :func:`model_fingerprint` of the model,
    config and bounds the grid was built from.
    """

    occupied: np.ndarray
    origin: np.ndarray
    resolution: float
    fingerprint: str

    def __post_init__(self) -> None:
        if self.occupied.ndim != 2 or self.occupied.dtype != np.bool_:
            raise NavMapError(
                f"occupied must be an (H, W) bool array, got {self.occupied.dtype} "
                f"{self.occupied.shape}"
            )
        if self.origin.shape != (2,):
            raise NavMapError(f"origin must be (2,) metres, got shape {self.origin.shape}")


def occupancy_grid(
    model: mujoco.MjModel,
    config: NavMapConfig,
    *,
    exclude_body: str | None = "robot",
    bounds: Bounds | None = None,
) -> OccupancyGrid:
    """Occupancy of a compiled model at its ``qpos0``; see the module docstring.

    Only ``config.resolution``, ``band`` and ``floor_height`` decide which cells are
    occupied; ``robot_radius`` pads the default bounds and enters the fingerprint.
    bounds: ((xmin, ymin), (xmax, ymax)) metres; default the XY extent of all
    non-robot geoms (and finite planes), padded by ``robot_radius + 2 * resolution``.
    """
    shapes = _scene_shapes(model, exclude_body)
    res, pad = config.resolution, config.robot_radius + 2 * config.resolution
    if bounds is None:
        pts = [s.vertices[:, :2] for s in shapes] + _plane_extents(model)
        if not pts:
            raise NavMapError("the model has no geometry besides the robot to map")
        every = np.concatenate(pts)
        lo, hi = every.min(axis=0) - pad, every.max(axis=0) + pad
    else:
        lo, hi = np.asarray(bounds[0], np.float64), np.asarray(bounds[1], np.float64)
        if not (np.all(np.isfinite([lo, hi])) and np.all(hi > lo)):
            raise NavMapError(f"bounds must be ((xmin, ymin), (xmax, ymax)), got {bounds}")
    origin = np.floor(lo / res) * res
    shape = (
        int(math.ceil((hi[1] - origin[1]) / res)),
        int(math.ceil((hi[0] - origin[0]) / res)),
    )
    if shape[0] * shape[1] > _MAX_CELLS:
        raise NavMapError(
            f"map of {hi - lo} m at {res} m is {shape[0]}x{shape[1]} cells (> {_MAX_CELLS});"
            " pass bounds=((xmin, ymin), (xmax, ymax)) or a coarser resolution"
        )
    raster = _Raster(shape, origin, res)
    z0 = config.floor_height
    _rasterise(shapes, raster, z0 + config.band[0], z0 + config.band[1])
    return OccupancyGrid(raster.finish(), origin, res, _fingerprint(model, shapes, config, bounds))
