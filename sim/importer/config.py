"""What ``clipnav import`` does: :class:`ImportConfig`, one field per command-line option."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from clipnav.sim.errors import ConfigError
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.mesh import UpAxis

DEFAULT_MAX_FACES = 150_000
"""Triangle budget: software rendering runs at ~11-12 M triangles/s, so 150k triangles
give ~18 four-camera 224 px steps/s (MUJOCO_NOTES: 200k -> ~13/s, 1M -> ~2.7/s)."""
DEFAULT_MAX_TEXTURE = 1024
"""Longest texture side, pixels: plenty for 224 px cameras (scan textures are 2048 px)."""


@dataclass(frozen=True)
class ImportConfig:
    """What ``clipnav import`` does; one field per command-line option (the string under
    each field is its help).

    up "y": ``(x, y, z)_file = (x, z, -y)_mp3d``; None: the axis most surfaces face along
    (habitat's mp3d ``.glb`` keep Matterport's Z up). house, or HM3D's semantic +
    semantic_txt (found next to ``mesh`` as ``<id>.semantic.glb/.txt`` when not given):
    without them, geometry only; a ``.house`` and HM3D semantics exclude each other.
    level: None imports all levels (the robot drives on level 0). check_up: refuse meshes
    whose floor does not face up.
    """

    mesh: Path
    """OBJ / GLB / glTF / PLY / DAE / STL / OFF file"""
    out: Path
    """scene directory to create"""
    up: UpAxis | None = None
    """the file's up axis: z (Matterport OBJ, habitat mp3d .glb) or y (Y-up glTF); default: detected from the geometry"""  # noqa: E501
    house: Path | None = None
    """Matterport .house: rooms and objects"""
    semantic: Path | None = None
    """HM3D <id>.semantic.glb (default: next to the mesh)"""
    semantic_txt: Path | None = None
    """HM3D <id>.semantic.txt (default: next to the .semantic.glb)"""
    max_faces: int = DEFAULT_MAX_FACES
    """triangle budget"""
    scale: float = 1.0
    """multiply coordinates (0.01: cm)"""
    level: int | None = None
    """import floor level K only (0 = lowest)"""
    name: str | None = None
    """scene name (default: .house or mesh file stem)"""
    max_texture_size: int = DEFAULT_MAX_TEXTURE
    """longest side, px"""
    overwrite: bool = False
    """replace an existing --out"""
    check_up: bool = True
    """skip the up-axis plausibility check"""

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
