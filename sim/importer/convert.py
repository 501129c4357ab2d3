"""``import_scene(ImportConfig) -> ImportSummary``: a scan mesh (+ ``.house``) -> scene dir.

Stages: load (trimesh; Z up, scaled) -> up-axis check and floor levels -> optional level
crop -> floor moved to z = 0 (the robot drives at z = 0) -> ``.house`` rooms, objects,
doors and triangle owners -> decimation to ``max_faces`` keeping UVs -> PNG textures and
one OBJ per (owner, material) -> collision boxes from the occupancy of the visual-only
scene -> ``scene.xml`` + ``robot.xml`` + ``scene.json`` (compiled as a self-check) ->
the final ``NavMap`` (cached as ``navmap.npz``) for the navigable area.

Everything is written into a temporary directory next to ``out`` and renamed at the end,
so a failed import leaves nothing behind. x and y keep the source frame (Matterport /
``.house`` / connectivity coordinates stay valid); only z moves.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from clipnav.sim.errors import ConfigError, NavMapError
from clipnav.sim.importer.collision import boxes_of, collision_grid
from clipnav.sim.importer.config import ImportConfig
from clipnav.sim.importer.decimate import decimate
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.hm3d import (
    SemanticEntry,
    assign_semantic_owners,
    check_colors,
    load_semantic_mesh,
    parse_semantic_txt,
    semantic_scene,
)
from clipnav.sim.importer.house import House
from clipnav.sim.importer.house_parser import load_house
from clipnav.sim.importer.levels import (
    Level,
    TriangleStats,
    check_up_axis,
    detect_levels,
    detect_up_axis,
)
from clipnav.sim.importer.mesh import LoadedMesh, Surface, UpAxis, compact, load_mesh, rotate_up
from clipnav.sim.importer.mjcf import scene_xml, write_assets
from clipnav.sim.importer.semantics import (
    assign_owners,
    check_extent,
    house_doors,
    house_objects,
    house_rooms,
)
from clipnav.sim.importer.summary import ImportSummary
from clipnav.sim.navmap import NAVMAP_FILE, NavMap, NavMapConfig
from clipnav.sim.scene import Door, Room, SceneMeta, SceneObject, load_scene, write_scene_dir
from tqdm import tqdm


def _all_triangles(surfaces: list[Surface]) -> np.ndarray:
    return np.concatenate([s.vertices[s.faces] for s in surfaces])


def _check_out(config: ImportConfig) -> None:
    out = config.out
    inputs = [p for p in (config.mesh, config.house, config.semantic, config.semantic_txt) if p]
    for path in inputs:
        if out.resolve() == Path(path).resolve() or out.resolve() in Path(path).resolve().parents:
            raise ScanImportError(
                f"--out {out} holds the input {path}; inputs are only read, so import "
                "into another directory"
            )
    if out.exists() and not config.overwrite and (out.is_file() or any(out.iterdir())):
        raise ScanImportError(
            f"{out} already exists; pass --overwrite to replace it or choose another --out"
        )
    if not out.parent.is_dir():
        raise ScanImportError(f"the parent directory of --out {out} does not exist")


def _crop(surfaces: list[Surface], level: Level) -> list[Surface]:
    """Triangles whose centroid z lies in the level's range."""
    out = []
    for s in surfaces:
        z = s.vertices[s.faces][:, :, 2].mean(axis=1)
        keep = (z >= level.z_lo) & (z < level.z_hi)
        if keep.any():
            out.append(compact(Surface(s.material, s.vertices, s.faces[keep], s.uv, s.owner)))
    return out


def _shift(surfaces: list[Surface], dz: float) -> list[Surface]:
    return [
        Surface(s.material, s.vertices - np.array([0.0, 0.0, dz]), s.faces, s.uv, s.owner)
        for s in surfaces
    ]


def _area(s: Surface) -> float:
    t = s.vertices[s.faces]
    return float(np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()) / 2


def _finish(tmp: Path, out: Path, overwrite: bool) -> None:
    """Move the finished ``tmp`` to ``out`` (replacing it when ``overwrite``)."""
    old = None
    if out.is_dir() and not any(out.iterdir()):
        out.rmdir()
    if out.exists():
        if not overwrite:
            raise ScanImportError(f"{out} appeared while importing; nothing was replaced")
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        out.rename(old / out.name)
    tmp.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


STAGES = (
    "load mesh",
    "levels, up check, semantics",
    "decimate",
    "write textures and meshes",
    "compile visual scene, collision boxes",
    "write scene, compile, navmap",
)


class _Stages:
    """A progress bar over :data:`STAGES` that also records each stage's seconds."""

    def __init__(self, progress: bool) -> None:
        self.done: list[tuple[str, float]] = []
        self.t0 = time.perf_counter()
        self.bar = tqdm(total=len(STAGES), desc=f"import: {STAGES[0]}", disable=not progress)

    def lap(self) -> None:
        """The current stage is finished."""
        elapsed = time.perf_counter() - self.t0 - sum(t for _, t in self.done)
        self.done.append((STAGES[len(self.done)], elapsed))
        self.bar.update(1)
        if len(self.done) < len(STAGES):
            self.bar.set_description(f"import: {STAGES[len(self.done)]}")


def import_scene(config: ImportConfig, *, progress: bool = True) -> ImportSummary:
    """Convert ``config.mesh`` into the scene directory ``config.out`` (module docstring).

    Raises :class:`ScanImportError` (or ``HouseError`` for a malformed ``.house``) and
    then leaves no output behind.
    """
    if not isinstance(config, ImportConfig):
        raise ConfigError(f"config must be an ImportConfig, got {type(config).__name__}")
    stages = _Stages(progress)
    try:
        return _import(config, progress, stages)
    finally:
        stages.bar.close()


@dataclass
class _Prepared:
    """The scan after loading, checks, level choice, semantics and decimation."""

    loaded: LoadedMesh
    surfaces: list[Surface]
    up: UpAxis
    levels: tuple[Level, ...]
    floor_z: float
    faces_in: int
    cell: float
    rooms: tuple[Room, ...] = ()
    objects: tuple[SceneObject, ...] = ()
    doors: tuple[Door, ...] = ()
    structural: int = 0
    semantic: tuple[Path, Path] | None = None
    notes: list[str] = field(default_factory=list)


def _prepare(config: ImportConfig, progress: bool, stages: _Stages) -> _Prepared:
    """Stages 1-3: load, up axis, levels, .house semantics, decimation (nothing written)."""
    house: House | None = load_house(config.house) if config.house is not None else None
    semantic = config.semantic_files()
    entries = parse_semantic_txt(semantic[1]) if semantic is not None else ()
    loaded = load_mesh(config.mesh, config.up or "z", config.scale)
    stages.lap()
    notes = list(loaded.notes)
    surfaces = loaded.surfaces
    stats = TriangleStats.of(_all_triangles(surfaces))
    up: UpAxis = config.up or detect_up_axis(stats)
    if config.up is None:
        notes.append(f"up axis: {up} (detected; pass --up to choose)")
        if up == "y":
            surfaces = rotate_up(surfaces, "y")
            stats = TriangleStats.of(_all_triangles(surfaces))
    if config.check_up:
        check_up_axis(stats, up)
    levels = detect_levels(stats, up)
    if config.level is not None and config.level >= len(levels):
        found = ", ".join(f"{lv.index}: floor z {lv.floor_z:.2f} m" for lv in levels)
        raise ScanImportError(f"--level {config.level} does not exist; levels found: {found}")
    if house is not None:
        tri = _all_triangles(surfaces).reshape(-1, 3)
        check_extent(house, tri.min(axis=0), tri.max(axis=0), str(config.house))
        if house.levels and len(house.levels) != len(levels):
            notes.append(
                f"the .house lists {len(house.levels)} levels, the mesh shows {len(levels)} "
                "floors; levels here are the mesh's (0 = lowest)"
            )
    level = levels[config.level if config.level is not None else 0]
    if config.level is not None:
        surfaces = _crop(surfaces, level)
        notes.append(
            f"imported level {level.index} of {len(levels)} (floor z {level.floor_z:.2f} m)"
        )
    elif len(levels) > 1:
        heights = ", ".join(f"{lv.floor_z:.2f}" for lv in levels)
        notes.append(
            f"{len(levels)} levels (floors at z {heights} m) imported; the robot drives on "
            "level 0, stairs and upper levels are not navigable (use --level K for another)"
        )
    surfaces = _shift(surfaces, level.floor_z)
    prep = _Prepared(loaded, surfaces, up, levels, level.floor_z, loaded.n_faces, 0.0, notes=notes)
    if house is not None:
        prep.rooms = house_rooms(house, levels, config.level, level.floor_z)
        prep.objects, sources, prep.structural = house_objects(
            house, prep.rooms, levels, config.level, level.floor_z
        )
        prep.doors = house_doors(house, prep.rooms)
        prep.surfaces = assign_owners(prep.surfaces, house, sources, prep.rooms, level.floor_z)
    elif semantic is not None:
        prep.semantic = semantic
        _hm3d(prep, semantic, entries, up, config, level)
    else:
        notes.append("no --house or HM3D semantics: geometry only (no rooms or objects)")
    stages.lap()
    prep.surfaces, prep.cell = decimate(prep.surfaces, config.max_faces, progress=progress)
    prep.surfaces = [s for s in prep.surfaces if _area(s) > 1e-8]
    if not prep.surfaces:
        raise ScanImportError(f"{config.mesh}: no triangles left on level {level.index}")
    if prep.cell:
        notes.append(f"decimated by vertex clustering, cell {prep.cell * 100:.1f} cm, UVs kept")
    stages.lap()
    return prep


def _hm3d(
    prep: _Prepared,
    files: tuple[Path, Path],
    entries: tuple[SemanticEntry, ...],
    up: UpAxis,
    config: ImportConfig,
    level: Level,
) -> None:
    """Rooms, objects and triangle owners from HM3D's semantic.glb + semantic.txt."""
    glb, txt = files
    mesh = load_semantic_mesh(glb, up, config.scale)
    check_colors(mesh, entries, txt)
    sem = semantic_scene(mesh, entries, level if config.level is not None else None, level.floor_z)
    prep.rooms, prep.objects, prep.structural = sem.rooms, sem.objects, sem.structural
    prep.surfaces = assign_semantic_owners(prep.surfaces, sem)
    prep.notes.append(
        f"HM3D semantics from {glb.name} + {txt.name}; room types guessed from their objects "
        f"for {sem.guessed_rooms} of {len(sem.rooms)} rooms (the others are 'room')"
    )


def _meta(config: ImportConfig, prep: _Prepared, n_boxes: int) -> SceneMeta:
    tri = _all_triangles(prep.surfaces).reshape(-1, 3)
    lo, hi = tri.min(axis=0), tri.max(axis=0)
    return SceneMeta(
        name=config.scene_name,
        source="import",
        bounds=(
            (round(float(lo[0]), 4), round(float(lo[1]), 4)),
            (round(float(hi[0]), 4), round(float(hi[1]), 4)),
        ),
        rooms=prep.rooms,
        objects=prep.objects,
        doors=prep.doors,
        geometry_only=config.house is None and prep.semantic is None,
        extra={
            "importer": {
                "mesh": config.mesh.name,
                "house": config.house.name if config.house else None,
                "semantic": [p.name for p in prep.semantic] if prep.semantic else None,
                "up": prep.up,
                "scale": config.scale,
                "level": config.level,
                "levels_floor_z": [lv.floor_z for lv in prep.levels],
                "floor_z": prep.floor_z,
                "faces_in": prep.faces_in,
                "faces_out": int(sum(len(s.faces) for s in prep.surfaces)),
                "decimation_cell_m": round(prep.cell, 5),
                "collision_boxes": n_boxes,
                "notes": prep.notes,
            }
        },
    )


def _import(config: ImportConfig, progress: bool, stages: _Stages) -> ImportSummary:
    _check_out(config)
    prep = _prepare(config, progress, stages)
    tmp = Path(tempfile.mkdtemp(prefix=f".{config.out.name}.importing-", dir=config.out.parent))
    try:
        lines, geoms, n_textures = write_assets(
            tmp / "assets", prep.loaded.materials, prep.surfaces, config.max_texture_size, progress
        )
        stages.lap()
        visual = tmp / "visual_only.xml"
        visual.write_text(scene_xml(config.scene_name, lines, geoms, [], robot=False))
        try:
            model = mujoco.MjModel.from_xml_path(str(visual))
        except ValueError as exc:
            raise ScanImportError(f"the converted meshes do not compile: {exc}") from exc
        visual.unlink()
        nav = NavMapConfig()
        boxes = boxes_of(collision_grid(model, nav), top=nav.band[1])
        stages.lap()
        xml = scene_xml(config.scene_name, lines, geoms, boxes)
        write_scene_dir(tmp, xml, _meta(config, prep, len(boxes)))  # compiles: a self-check
        try:
            navmap = NavMap.from_model(load_scene(tmp).model, nav)
        except NavMapError as exc:
            raise ScanImportError(f"no navigable space in the imported scan: {exc}") from exc
        navmap.save(tmp / NAVMAP_FILE)
        stages.lap()
        _finish(tmp, config.out, config.overwrite)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ImportSummary(
        out=config.out,
        name=config.scene_name,
        mesh=config.mesh,
        up=prep.up,
        faces_in=prep.faces_in,
        faces_out=int(sum(len(s.faces) for s in prep.surfaces)),
        parts=len(prep.surfaces),
        materials=len({s.material for s in prep.surfaces}),
        textures=n_textures,
        decimation_cell=prep.cell,
        levels=tuple(lv.floor_z for lv in prep.levels),
        level=config.level,
        floor_z=prep.floor_z,
        rooms=len(prep.rooms),
        objects=len(prep.objects),
        structural_objects=prep.structural,
        geometry_only=config.house is None and prep.semantic is None,
        collision_boxes=len(boxes),
        navigable_area_m2=navmap.area_m2,
        notes=tuple(prep.notes),
        seconds=time.perf_counter() - stages.t0,
        stage_seconds=tuple(stages.done),
    )
