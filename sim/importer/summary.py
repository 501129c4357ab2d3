"""What an import did, for people (``text()``) and for code (the fields)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class ImportSummary:
    """faces_in/out: triangles before/after level crop and decimation. parts: mesh geoms.
    materials: materials used; textures: PNG textures written. decimation_cell: vertex
    clustering cell, metres (0: none). levels: floor heights found, metres in the source
    frame; level: the one imported (None: all); floor_z: source height moved to z = 0.
    structural_objects: .house walls/floors/ceilings left out of the objects.
    navigable_area_m2: navigable area of the final NavMap (robot radius 0.2 m).
    notes: fallbacks and decisions (also raised as ScanImportWarning where they are
    fallbacks). seconds: wall time of the whole import; stage_seconds: per stage."""

    out: Path
    name: str
    mesh: Path
    up: str
    faces_in: int
    faces_out: int
    parts: int
    materials: int
    textures: int
    decimation_cell: float
    levels: tuple[float, ...]
    level: int | None
    floor_z: float
    rooms: int
    objects: int
    structural_objects: int
    geometry_only: bool
    collision_boxes: int
    navigable_area_m2: float
    notes: tuple[str, ...]
    seconds: float
    stage_seconds: tuple[tuple[str, float], ...] = ()

    def text(self) -> str:
        """A multi-line report for the terminal."""
        levels = ", ".join(f"{z:.2f}" for z in self.levels)
        which = "all" if self.level is None else str(self.level)
        semantics = (
            "geometry only (no .house or HM3D semantics)"
            if self.geometry_only
            else f"{self.rooms} rooms, {self.objects} objects "
            f"({self.structural_objects} walls/floors/ceilings left to the rooms)"
        )
        lines = [
            f"wrote {self.out}: scene {self.name!r} from {self.mesh.name} (up {self.up})",
            f"  faces      {self.faces_in:,} in -> {self.faces_out:,} out, {self.parts} parts, "
            f"{self.materials} materials, {self.textures} textures converted to PNG",
            f"  levels     floors at z = {levels} m; imported {which}, "
            f"z {self.floor_z:+.2f} m moved to 0",
            f"  semantics  {semantics}",
            f"  collision  {self.collision_boxes} boxes; navigable area "
            f"{self.navigable_area_m2:.1f} m2",
        ]
        lines += [f"  note       {n}" for n in self.notes]
        lines.append(f"  done in {self.seconds:.1f} s")
        return "\n".join(lines)
