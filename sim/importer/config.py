"""What ``clipnav import`` does: :class:`ImportConfig`, one field per command-line option."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from sim.errors import ConfigError
from sim.importer.errors import ScanImportError
from sim.importer.mesh import UpAxis

DEFAULT_MAX_FACES = 150_000
"""Triangle budget: software rendering runs at ~11-12 M triangles/s, so 150k triangles
give ~18 four-camera 224 px steps/s (MUJOCO_NOTES: 200k -> ~13/s, 1M -> ~2.7/s)."""
DEFAULT_MAX_TEXTURE = 1024
"""Longest texture side, pixels: plenty for 224 px cameras (scan textures are 2048 px)."""


@dataclass(frozen=True)
class ImportConfig:
    """What ``clipnav import`` does; one field per command-line option.

    mesh: OBJ / GLB / glTF / PLY / DAE / STL / OFF file. out: scene directory to create.
    up: the file's up axis, "z" (Matterport raw OBJ) or "y" (Y-up glTF:
    ``(x, y, z)_file = (x, z, -y)_mp3d``); None: detected from the geometry (the axis most
    surfaces face along; habitat's mp3d ``.glb`` keep Matterport's Z up).
    house: Matterport ``.house`` with rooms and objects. semantic / semantic_txt: HM3D's
    ``<id>.semantic.glb`` and ``<id>.semantic.txt`` (default: those files next to
    ``mesh`` when both exist; a ``.house`` and HM3D semantics exclude each other).
    Neither: geometry only.
    max_faces: triangle budget after decimation. scale: multiplies coordinates (use
    0.01 for centimetres). level: import only this floor level (0 = lowest), else all
    (the robot drives on level 0). name: scene name (default: the .house or mesh stem).
    max_texture_size: longest texture side, pixels. overwrite: replace an existing
    ``out``. check_up: refuse meshes whose floor does not face up.
    """

    mesh: Path
    out: Path
    up: UpAxis | None = None
    house: Path | None = None
    semantic: Path | None = None
    semantic_txt: Path | None = None
    max_faces: int = DEFAULT_MAX_FACES
    scale: float = 1.0
    level: int | None = None
    name: str | None = None
    max_texture_size: int = DEFAULT_MAX_TEXTURE
    overwrite: bool = False
    check_up: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh", Path(self.mesh))
        object.__setattr__(self, "out", Path(self.out))
        for key in ("house", "semantic", "semantic_txt"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, Path(getattr(self, key)))
        if self.house is not None and (self.semantic or self.semantic_txt):
            raise ConfigError(
                "give either a .house (Matterport3D) or HM3D semantics "
                "(.semantic.glb + .semantic.txt), not both"
            )
        if self.up not in (None, "z", "y"):
            raise ConfigError(
                f"up must be 'z' or 'y' (or None: from the file type), got {self.up!r}"
            )
        if not isinstance(self.max_faces, int) or self.max_faces < 1000:
            raise ConfigError(f"max_faces must be an int >= 1000, got {self.max_faces!r}")
        if not (
            isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale > 0
        ):
            raise ConfigError(f"scale must be a positive number, got {self.scale!r}")
        if self.level is not None and (not isinstance(self.level, int) or self.level < 0):
            raise ConfigError(f"level must be an int >= 0 or None (all levels), got {self.level!r}")
        if not isinstance(self.max_texture_size, int) or not 16 <= self.max_texture_size <= 8192:
            raise ConfigError(
                "max_texture_size must be an int in [16, 8192] pixels, "
                f"got {self.max_texture_size!r}"
            )

    def semantic_files(self) -> tuple[Path, Path] | None:
        """(semantic.glb, semantic.txt) to use: the given ones, a given one's sibling, or
        ``<id>.semantic.glb/.txt`` next to ``mesh`` (``<id>`` = the name before its first
        dot) when both exist and no ``.house`` is given; None when there are none."""
        if self.house is not None:
            return None

        def sibling(path: Path, suffix: str) -> Path:
            return path.with_name(path.name.split(".")[0] + suffix)

        glb = self.semantic or sibling(self.semantic_txt or self.mesh, ".semantic.glb")
        txt = self.semantic_txt or sibling(glb, ".semantic.txt")
        given = self.semantic is not None or self.semantic_txt is not None
        if glb.resolve() == self.mesh.resolve():
            return None
        if given:
            for path in (glb, txt):
                if not path.is_file():
                    raise ScanImportError(f"HM3D semantics: no file at {path}")
            return glb, txt
        return (glb, txt) if glb.is_file() and txt.is_file() else None

    @property
    def scene_name(self) -> str:
        """``name``, else the .house stem (the scan id), else the mesh stem without
        ``.basis`` / ``.semantic``; characters other than [A-Za-z0-9_.-] become ``_``."""
        raw = self.name or (self.house.stem if self.house else self.mesh.name.split(".")[0])
        return re.sub(r"[^A-Za-z0-9_.-]", "_", raw) or "scan"
