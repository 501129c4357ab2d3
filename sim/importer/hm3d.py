"""HM3D-Semantics on an imported scan: ``*.semantic.glb`` + ``*.semantic.txt`` -> rooms,
objects and the owner of every triangle.

``<id>.semantic.txt``: the line ``HM3D Semantic Annotations``, then one object a line,
``instanceID,HEXRGB,"category",regionID`` (e.g. ``12,9DA0B1,"dining table",3``).
``<id>.semantic.glb``: the scan's geometry with each object's triangles painted in its
colour (per-vertex ``COLOR_0``, or a texture sampled at each triangle's centre), in the
frame of ``<id>.basis.glb``.

Derived here, in the importer's frame (Z up, floor at z = 0):

- objects (``obj_<instanceID>``): axis-aligned box of the object's semantic triangles,
  its room ``room_<regionID>``; structural categories
  (:data:`sim.importer.house.STRUCTURAL_CATEGORIES`) are not objects, their triangles
  belong to their region's room;
- rooms (``room_<regionID>``): floor outline = convex hull in x, y of the region's
  upward-facing triangles near its lowest ones (:func:`_floor_outline`); the type is
  guessed from the objects in it (:data:`ROOM_OF_CATEGORY`: HM3D regions carry no room
  label), "room" when nothing tells;
- triangle owners: each render-mesh triangle takes the owner of the nearest semantic
  triangle centroid within :data:`MATCH_DISTANCE`, else ``scan``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import trimesh
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.house import STRUCTURAL_CATEGORIES, object_id, room_id
from clipnav.sim.importer.levels import Level
from clipnav.sim.importer.mesh import UP_ROTATIONS, Surface, UpAxis, compact, read_scene
from clipnav.sim.importer.semantics import numbered_names
from clipnav.sim.scene import Room, SceneObject
from scipy.spatial import ConvexHull, QhullError, cKDTree

SEMANTIC_HEADER = "HM3D Semantic Annotations"
MATCH_DISTANCE = 0.1
"""Metres: a render triangle farther than this from every semantic triangle is ``scan``."""
FLOOR_BAND = 0.3
"""Metres above a region's floor that still count as floor for its outline."""
_LINE = re.compile(r'^\s*(-?\d+)\s*,\s*([0-9A-Fa-f]{6})\s*,\s*"(.*)"\s*,\s*(-?\d+)\s*$')

ROOM_OF_CATEGORY: dict[str, str] = {
    "bed": "bedroom",
    "toilet": "bathroom",
    "shower": "bathroom",
    "bathtub": "bathroom",
    "stove": "kitchen",
    "oven": "kitchen",
    "refrigerator": "kitchen",
    "fridge": "kitchen",
    "kitchen cabinet": "kitchen",
    "dishwasher": "kitchen",
    "microwave": "kitchen",
    "sofa": "living room",
    "couch": "living room",
    "tv": "living room",
    "dining table": "dining room",
    "desk": "office",
    "office chair": "office",
}
"""Object category -> the room type it suggests; a region takes the most suggested type."""


@dataclass(frozen=True)
class SemanticEntry:
    """One ``.semantic.txt`` line: instance id, colour 0xRRGGBB, category, region id."""

    id: int
    color: int
    category: str
    region: int

    @property
    def hex(self) -> str:
        return f"{self.color:06X}"


def parse_semantic_txt(path: Path) -> tuple[SemanticEntry, ...]:
    """Entries of an HM3D ``.semantic.txt``; :class:`ScanImportError` names the bad line."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ScanImportError(f"cannot read {path}: {exc}") from exc
    if not lines or lines[0].strip() != SEMANTIC_HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise ScanImportError(
            f"{path} is not an HM3D .semantic.txt: first line is {first!r}, "
            f"expected {SEMANTIC_HEADER!r}"
        )
    entries: list[SemanticEntry] = []
    colors: dict[int, int] = {}
    for number, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            continue
        m = _LINE.match(raw)
        if m is None:
            raise ScanImportError(
                f'{path}:{number}: expected instanceID,HEXRGB,"category",regionID, got {raw!r}'
            )
        entry = SemanticEntry(int(m[1]), int(m[2], 16), m[3].strip().lower(), int(m[4]))
        if entry.color in colors:
            raise ScanImportError(
                f"{path}:{number}: colour {entry.hex} already used by line {colors[entry.color]}"
            )
        colors[entry.color] = number
        entries.append(entry)
    return tuple(entries)


@dataclass(frozen=True)
class SemanticMesh:
    """triangles (T, 3, 3) metres in the importer's frame (Z up, before the floor shift);
    colors (T,) int64 0xRRGGBB of each triangle (its first corner's colour)."""

    triangles: np.ndarray
    colors: np.ndarray


def load_semantic_mesh(path: Path, up: UpAxis, scale: float) -> SemanticMesh:
    """The vertex-coloured semantic mesh, turned like the render mesh (``up``, ``scale``)."""
    scene = read_scene(Path(path))
    rot = UP_ROTATIONS[up] * float(scale)
    tris, cols = [], []
    for node in scene.graph.nodes_geometry:
        transform, gname = scene.graph[node]
        geom = scene.geometry[gname]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        verts = np.asarray(geom.vertices, dtype=np.float64)
        verts = (verts @ transform[:3, :3].T + transform[:3, 3]) @ rot.T
        faces = np.asarray(geom.faces, dtype=np.int64)
        rgb = _triangle_rgb(geom.visual, faces, f"{path.name}: mesh {gname!r}")
        tris.append(verts[faces])
        cols.append((rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2])
    if not tris:
        raise ScanImportError(f"{path} holds no triangles")
    return SemanticMesh(np.concatenate(tris), np.concatenate(cols))


def _triangle_rgb(visual: object, faces: np.ndarray, what: str) -> np.ndarray:
    """(T, 3) int64 colour of each triangle: its first corner's vertex colour, or the
    texture pixel (nearest) at the mean of its corners' UVs for a textured mesh."""
    if isinstance(visual, trimesh.visual.ColorVisuals) and visual.kind == "vertex":
        return np.asarray(visual.vertex_colors, dtype=np.int64)[faces[:, 0], :3]
    if isinstance(visual, trimesh.visual.TextureVisuals) and visual.uv is not None:
        mat = visual.material
        image = getattr(mat, "baseColorTexture", None) or getattr(mat, "image", None)
        if image is not None:
            pixels = np.asarray(image.convert("RGB"), dtype=np.int64)  # (H, W, 3)
            h, w = pixels.shape[:2]
            uv = np.asarray(visual.uv, dtype=np.float64)[faces].mean(axis=1)  # v up
            col = np.clip(np.floor(uv[:, 0] % 1.0 * w), 0, w - 1).astype(np.int64)
            row = np.clip(np.floor((1.0 - uv[:, 1] % 1.0) * h), 0, h - 1).astype(np.int64)
            return pixels[row, col]
    raise ScanImportError(
        f"{what} has neither per-vertex colours (COLOR_0) nor a colour texture; an HM3D "
        ".semantic.glb paints every object's triangles in its colour"
    )


def check_colors(mesh: SemanticMesh, entries: tuple[SemanticEntry, ...], txt: Path) -> None:
    """Raise :class:`ScanImportError` when a mesh colour has no ``.semantic.txt`` line."""
    known = np.array(sorted(e.color for e in entries), dtype=np.int64)
    missing = ~np.isin(mesh.colors, known)
    if missing.any():
        first = int(mesh.colors[np.flatnonzero(missing)[0]])
        n_colors = len(np.unique(mesh.colors[missing]))
        raise ScanImportError(
            f"{txt.name} does not match the semantic mesh: colour {first:06X} (the first of "
            f"{n_colors} unmatched colour(s), {int(missing.sum())} triangles) has no line in "
            "it. Are they files of the same scan?"
        )


@dataclass(frozen=True)
class SemanticScene:
    """rooms and objects for scene.json, structural: entries left to the rooms, and the
    owner name of every semantic triangle (``owners[codes]``) with their centroids."""

    rooms: tuple[Room, ...]
    objects: tuple[SceneObject, ...]
    structural: int
    centroids: np.ndarray
    codes: np.ndarray
    owners: tuple[str, ...]
    guessed_rooms: int


def _room_type(categories: list[str]) -> str:
    votes: dict[str, int] = {}
    for c in categories:
        if c in ROOM_OF_CATEGORY:
            votes[ROOM_OF_CATEGORY[c]] = votes.get(ROOM_OF_CATEGORY[c], 0) + 1
    if not votes:
        return "room"
    return max(sorted(votes), key=lambda t: votes[t])


def _floor_outline(tri: np.ndarray) -> tuple[np.ndarray | None, float]:
    """(convex hull (N, 2) of a region's floor, floor height) from its triangles (T, 3, 3):
    the upward-facing ones (normal z >= 0.9) within FLOOR_BAND of the region's 2nd
    percentile upward height, so a ceiling or a stray triangle does not widen the room;
    all its triangles when none face up."""
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    up = normal[:, 2] >= 0.9 * np.maximum(np.linalg.norm(normal, axis=1), 1e-18)
    if not up.any():
        return _hull(tri[:, :, :2].reshape(-1, 2)), float(tri[:, :, 2].min())
    z = tri[up][:, :, 2].mean(axis=1)
    floor_z = float(np.percentile(z, 2))
    floor = tri[up][z <= floor_z + FLOOR_BAND]
    return _hull(floor[:, :, :2].reshape(-1, 2)), floor_z


def _hull(points: np.ndarray) -> np.ndarray | None:
    """(N, 2) counter-clockwise convex hull, or None for degenerate point sets."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    return points[hull.vertices]  # qhull gives 2-D hulls counter-clockwise


def semantic_scene(
    mesh: SemanticMesh,
    entries: tuple[SemanticEntry, ...],
    level: Level | None,
    z_shift: float,
) -> SemanticScene:
    """Rooms, objects and triangle owners (module docstring) on ``level`` (None: all);
    z moved by ``-z_shift`` like the render mesh."""
    tri = mesh.triangles
    keep = np.ones(len(tri), dtype=bool)
    if level is not None:
        z = tri[:, :, 2].mean(axis=1)
        keep = (z >= level.z_lo) & (z < level.z_hi)
    tri = tri[keep] - np.array([0.0, 0.0, z_shift])
    palette = np.array([e.color for e in entries], dtype=np.int64)
    by_palette = np.argsort(palette)
    # [T] index into entries of every triangle (check_colors made sure each colour is there)
    k = by_palette[np.searchsorted(palette[by_palette], mesh.colors[keep])]
    structural = np.array([e.category in STRUCTURAL_CATEGORIES for e in entries], dtype=bool)
    region_of = np.array([e.region for e in entries], dtype=np.int64)[k]
    rooms: list[Room] = []
    for r, sel in _groups(region_of):
        if r < 0:
            continue
        poly, floor_z = _floor_outline(tri[sel])
        if poly is None:
            continue
        cats = [entries[i].category for i in np.unique(k[sel]) if not structural[i]]
        rooms.append(
            Room(
                id=room_id(int(r)),
                type=_room_type(cats),
                name=_room_type(cats),
                polygon=tuple((round(float(x), 4), round(float(y), 4)) for x, y in poly),
                floor_height=round(floor_z, 4),
            )
        )
    names = numbered_names([r.type for r in rooms])
    rooms = [replace(r, name=name) for r, name in zip(rooms, names, strict=True)]
    kept_rooms = {r.id for r in rooms}
    owners: list[str] = ["scan"]
    owner_of_entry = np.zeros(len(entries), dtype=np.int64)  # 0: "scan"
    for i, e in enumerate(entries):
        if structural[i] and room_id(e.region) in kept_rooms:
            owner_of_entry[i] = _index(owners, room_id(e.region))
    objects: list[SceneObject] = []
    for i, sel in _groups(k):
        e = entries[int(i)]
        if structural[i]:
            continue
        pts = tri[sel].reshape(-1, 3)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, size = (lo + hi) / 2, hi - lo
        rid = room_id(e.region)
        objects.append(
            SceneObject(
                id=object_id(e.id),
                category=e.category,
                room_id=rid if rid in kept_rooms else None,
                position=(
                    round(float(centre[0]), 4),
                    round(float(centre[1]), 4),
                    round(float(centre[2]), 4),
                ),
                size=tuple(round(float(s), 4) for s in size),  # type: ignore[arg-type]
            )
        )
        owner_of_entry[i] = _index(owners, object_id(e.id))
    guessed = sum(1 for r in rooms if r.type != "room")
    return SemanticScene(
        rooms=tuple(rooms),
        objects=tuple(objects),
        structural=int(structural.sum()),
        centroids=tri.mean(axis=1),
        codes=owner_of_entry[k],
        owners=tuple(owners),
        guessed_rooms=guessed,
    )


def _groups(labels: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(label, indices with that label) for each distinct label, in increasing order."""
    order = np.argsort(labels, kind="stable")
    values, starts = np.unique(labels[order], return_index=True)
    ends = np.append(starts[1:], len(order))
    return [(int(v), order[a:b]) for v, a, b in zip(values, starts, ends, strict=True)]


def _index(names: list[str], name: str) -> int:
    if name not in names:
        names.append(name)
    return names.index(name)


def assign_semantic_owners(surfaces: list[Surface], sem: SemanticScene) -> list[Surface]:
    """Split every render surface by the owner of the nearest semantic triangle."""
    tree = cKDTree(sem.centroids)
    out: list[Surface] = []
    for s in surfaces:
        dist, nearest = tree.query(s.vertices[s.faces].mean(axis=1))
        codes = np.where(dist <= MATCH_DISTANCE, sem.codes[nearest], 0)
        for code, idx in _groups(codes):
            used, inverse = np.unique(s.faces[idx], return_inverse=True)
            uv = None if s.uv is None else s.uv[used]
            part = Surface(
                s.material, s.vertices[used], inverse.reshape(-1, 3), uv, sem.owners[code]
            )
            out.append(compact(part))
    return out
