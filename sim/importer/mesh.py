"""Load a scan mesh with trimesh into Z-up surfaces, one per material.

Every geometry node of the file (OBJ groups, glTF nodes, a PLY) is posed by its scene
graph transform, turned to clipnav's Z-up frame and scaled; geometries that share a
material are merged. A surface carries UVs only when its material has a decoded texture.
Vertex- or face-coloured meshes (PLY scans) are quantised into at most
:data:`VERTEX_COLOR_CLUSTERS` flat-coloured surfaces, because MuJoCo meshes cannot carry
per-vertex colours.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass, field
from importlib.util import find_spec
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh
from clipnav.sim.importer.errors import ScanImportError, ScanImportWarning
from clipnav.sim.importer.gltf import check_extensions, decode_glb, needs_decoding, read_gltf
from clipnav.sim.importer.textures import gltf_textures, mtl_texture_refs
from PIL import Image
from scipy.cluster.vq import kmeans2, vq

UpAxis = Literal["z", "y"]
RGBA = tuple[float, float, float, float]

SUPPORTED_SUFFIXES: tuple[str, ...] = (".obj", ".glb", ".gltf", ".ply", ".dae", ".stl", ".off")

UP_ROTATIONS: dict[str, np.ndarray] = {
    "z": np.eye(3),
    # habitat: (x, y, z)_habitat = (x, z, -y)_mp3d, so (x, y, z)_mp3d = (x, -z, y)_habitat
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}
"""File frame -> clipnav frame (Z up): ``p_clipnav = R @ p_file`` (proper rotations)."""

_Piece = tuple[np.ndarray, np.ndarray, "np.ndarray | None"]
"""(vertices (N, 3), faces (T, 3), uv (N, 2) or None) of one geometry node."""

UNNAMED = "material"
"""Name given to materials the file leaves unnamed."""

VERTEX_COLOR_CLUSTERS = 24
"""Flat materials a vertex-coloured mesh is quantised into (k-means on face colours)."""


@dataclass(frozen=True)
class MaterialSpec:
    """A material: rgba in [0, 1]; image is the texture or None (flat colour).

    note: why a texture the file asked for is missing, else None.
    """

    name: str
    rgba: RGBA
    image: Image.Image | None = None
    note: str | None = None


@dataclass
class Surface:
    """Triangles of one material: vertices (N, 3) float64 metres, Z up; faces (T, 3)
    int64; uv (N, 2) float64 OBJ convention (v up) or None. owner: the scene.json id
    (``obj_12``, ``room_3``) or ``scan`` that the triangles belong to."""

    material: int
    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray | None = None
    owner: str = "scan"


@dataclass
class LoadedMesh:
    """surfaces (one per material, any order), materials, and notes for the summary."""

    surfaces: list[Surface]
    materials: list[MaterialSpec]
    notes: list[str] = field(default_factory=list)

    @property
    def n_faces(self) -> int:
        return int(sum(len(s.faces) for s in self.surfaces))


def rotate_up(surfaces: list[Surface], up: UpAxis) -> list[Surface]:
    """Surfaces loaded with ``up="z"`` (the file frame) turned as if loaded with ``up``."""
    rot = UP_ROTATIONS[up]
    return [Surface(s.material, s.vertices @ rot.T, s.faces, s.uv, s.owner) for s in surfaces]


def _warn(notes: list[str], text: str) -> None:
    notes.append(text)
    warnings.warn(text, ScanImportWarning, stacklevel=3)


def read_scene(path: Path, notes: list[str] | None = None) -> trimesh.Scene:
    """The file as a trimesh scene; compressed glTF (Draco, meshopt, KTX2/Basis) is
    decoded first (:mod:`sim.importer.gltf`), with a line in ``notes`` saying so."""
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise ScanImportError(
            f"unsupported mesh file {path.name!r}; supported: {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if suffix == ".dae" and find_spec("collada") is None:
        raise ScanImportError("reading .dae needs pycollada: pip install pycollada")
    if not path.is_file():
        raise ScanImportError(f"no mesh file at {path}")
    try:
        with open(path, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise ScanImportError(f"cannot read mesh {path}: {exc}") from exc
    source: Path | io.BytesIO = path
    kind = None
    if suffix in (".glb", ".gltf"):
        header, _ = read_gltf(path)
        check_extensions(header, path.name)
        if needs_decoding(header):
            blob, decoded = decode_glb(path)
            source, kind = io.BytesIO(blob), "glb"
            if notes is not None:
                notes.append(decoded.note())
    try:
        loaded = trimesh.load(source, file_type=kind, force="scene", process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types for corrupt files
        raise ScanImportError(f"cannot read mesh {path}: {type(exc).__name__}: {exc}") from exc
    if not isinstance(loaded, trimesh.Scene):
        raise ScanImportError(f"cannot read mesh {path}: trimesh returned {type(loaded).__name__}")
    return loaded


def _rgba(color: np.ndarray | None) -> RGBA:
    """An RGB(A) colour in 0-255 or 0-1 (None: light grey) as opaque RGBA in [0, 1]."""
    c = np.asarray(color if color is not None else [200, 200, 200, 255], dtype=np.float64)
    c = c / 255.0 if c.max() > 1.0 else c
    c = np.concatenate([c.reshape(-1)[:4], [1.0] * 4])[:4]
    return (float(c[0]), float(c[1]), float(c[2]), 1.0)


def _material_of(visual: object) -> tuple[str, Image.Image | None, RGBA, bool]:
    """(name, image, rgba, is_pbr) of a TextureVisuals' material."""
    mat = getattr(visual, "material", None)
    name = str(getattr(mat, "name", None) or UNNAMED)
    if isinstance(mat, trimesh.visual.material.PBRMaterial):
        image = mat.baseColorTexture
        return name, image, _rgba(mat.baseColorFactor), True
    image = getattr(mat, "image", None)
    return name, image, _rgba(getattr(mat, "diffuse", None)), False


def load_mesh(path: Path, up: UpAxis, scale: float = 1.0) -> LoadedMesh:
    """Read ``path`` and return its surfaces in clipnav's frame (``UP_ROTATIONS[up]``,
    then times ``scale``). Raises :class:`ScanImportError` for unreadable files."""
    path = Path(path)
    notes: list[str] = []
    scene = read_scene(path, notes)
    rot = UP_ROTATIONS[up] * float(scale)
    expected: dict[str, str] = {}
    if path.suffix.lower() == ".obj":
        expected = mtl_texture_refs(path)
    elif path.suffix.lower() in (".glb", ".gltf"):
        info = gltf_textures(path)
        expected = {name: "embedded texture" for name in info.textured_materials}
        if expected:
            expected[UNNAMED] = "embedded texture"  # trimesh drops glTF names it wrote itself
    # material key -> (MaterialSpec, list of (vertices, faces, uv))
    groups: dict[tuple[object, ...], tuple[MaterialSpec, list[_Piece]]] = {}
    colored: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    skipped = 0
    for node in scene.graph.nodes_geometry:
        transform, gname = scene.graph[node]
        geom = scene.geometry[gname]
        if not isinstance(geom, trimesh.Trimesh):
            skipped += 1
            continue
        if len(geom.faces) == 0:
            continue
        verts = np.asarray(geom.vertices, dtype=np.float64)
        verts = (verts @ transform[:3, :3].T + transform[:3, 3]) @ rot.T
        faces = np.asarray(geom.faces, dtype=np.int64)
        if np.linalg.det(transform[:3, :3]) < 0:  # a mirroring node: keep the faces' fronts
            faces = faces[:, ::-1]
        visual = geom.visual
        kind = getattr(visual, "kind", None)
        if kind in ("vertex", "face") and isinstance(visual, trimesh.visual.ColorVisuals):
            colored.append((verts, faces, _face_colors(visual, faces, kind == "face")))
            continue
        name, image, rgba, pbr = (
            _material_of(visual) if kind == "texture" else ("default", None, _rgba(None), False)
        )
        uv = getattr(visual, "uv", None)
        note = None
        if image is None and name in expected and (uv is not None or name != UNNAMED):
            note = (
                f"material {name!r}: texture {expected[name]} could not be loaded; "
                "drawn in its flat colour"
            )
        if image is not None and uv is not None:
            key: tuple[object, ...] = (name, id(image), rgba if pbr else None)
            rgba = rgba if pbr else (1.0, 1.0, 1.0, 1.0)
            uv = np.asarray(uv, dtype=np.float64)
        else:
            key, image, uv = (name, None, rgba), None, None
        spec = MaterialSpec(name=name, rgba=rgba, image=image, note=note)
        groups.setdefault(key, (spec, []))[1].append((verts, faces, uv))
    if skipped:
        notes.append(f"{skipped} non-triangle geometries (points, lines) were left out")
    materials: list[MaterialSpec] = []
    surfaces: list[Surface] = []
    for spec, pieces in groups.values():
        surfaces.append(_merge(len(materials), pieces))
        materials.append(spec)
    if colored:
        _quantise(colored, materials, surfaces, notes)
    bad_vertices = sum(int((~np.isfinite(s.vertices).all(axis=1)).sum()) for s in surfaces)
    if bad_vertices:
        bad_faces = sum(
            int((~np.isfinite(s.vertices).all(axis=1))[s.faces].any(axis=1).sum()) for s in surfaces
        )
        _warn(
            notes,
            f"{path.name}: {bad_vertices} vertices have NaN or infinite coordinates; the "
            f"{bad_faces} faces that use them were left out",
        )
    surfaces = [c for c in (compact(s) for s in surfaces) if len(c.faces)]
    missing = [m.note for m in materials if m.note]
    for text in missing:
        _warn(notes, str(text))
    loaded = LoadedMesh(surfaces=surfaces, materials=materials, notes=notes)
    if loaded.n_faces == 0:
        raise ScanImportError(f"{path} holds no triangles (an empty mesh or only points/lines)")
    return loaded


def _merge(material: int, pieces: list[_Piece]) -> Surface:
    offsets = np.cumsum([0] + [len(p[0]) for p in pieces])
    verts = np.concatenate([p[0] for p in pieces])
    faces = np.concatenate([p[1] + o for p, o in zip(pieces, offsets[:-1], strict=True)])
    uvs = [p[2] for p in pieces if p[2] is not None]
    uv = np.concatenate(uvs) if len(uvs) == len(pieces) else None
    return Surface(material=material, vertices=verts, faces=faces, uv=uv)


def _face_colors(
    visual: trimesh.visual.ColorVisuals, faces: np.ndarray, per_face: bool
) -> np.ndarray:
    """(T, 3) float64 face colours in [0, 1] (per-face colours, or the mean of the
    corners' vertex colours)."""
    if per_face:
        return np.asarray(visual.face_colors, dtype=np.float64)[:, :3] / 255.0
    vc = np.asarray(visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0
    return vc[faces].mean(axis=1)


def _quantise(
    colored: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    materials: list[MaterialSpec],
    surfaces: list[Surface],
    notes: list[str],
) -> None:
    """Split vertex-coloured triangles into <= VERTEX_COLOR_CLUSTERS flat-colour surfaces
    (k-means on face colours, fixed seed so imports are reproducible)."""
    offsets = np.cumsum([0] + [len(v) for v, _, _ in colored])
    verts = np.concatenate([v for v, _, _ in colored])
    faces = np.concatenate([f + o for (_, f, _), o in zip(colored, offsets[:-1], strict=True)])
    colors = np.concatenate([c for _, _, c in colored])
    distinct = np.unique(np.round(colors * 255).astype(np.int64), axis=0)
    k = int(min(VERTEX_COLOR_CLUSTERS, len(distinct)))
    if k <= 1:
        centroids, labels = colors[:1], np.zeros(len(colors), dtype=np.int64)
    else:
        sample = colors[np.random.default_rng(0).permutation(len(colors))[:50_000]]
        centroids, _ = kmeans2(sample, k, seed=0, minit="++")
        labels, _ = vq(colors, centroids)
    for j, c in enumerate(centroids):
        mask = labels == j
        if not mask.any():
            continue
        rgba = (float(c[0]), float(c[1]), float(c[2]), 1.0)
        surfaces.append(Surface(material=len(materials), vertices=verts, faces=faces[mask]))
        materials.append(MaterialSpec(name=f"vertex_color_{j}", rgba=rgba))
    _warn(
        notes,
        f"vertex colours quantised to {len(centroids)} flat materials (MuJoCo meshes cannot "
        "carry per-vertex colour)",
    )


def compact(surface: Surface) -> Surface:
    """The surface without degenerate faces (a repeated corner), faces touching
    non-finite vertices, and vertices no face uses (renumbered in first-use order)."""
    faces = surface.faces
    finite = np.all(np.isfinite(surface.vertices), axis=1)
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    keep &= finite[faces].all(axis=1)
    faces = faces[keep]
    used, inverse = np.unique(faces.reshape(-1), return_inverse=True)
    uv = None if surface.uv is None else surface.uv[used]
    return Surface(
        material=surface.material,
        vertices=surface.vertices[used],
        faces=inverse.reshape(-1, 3).astype(np.int64),
        uv=uv,
        owner=surface.owner,
    )
