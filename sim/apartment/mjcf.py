"""A tiny MJCF writer: geoms, bodies, textures and materials as values, then one document.

Numbers are written with fixed precision so the same inputs give the same bytes.
Rotations are 3x3 matrices (columns = the local axes in the parent frame), written as quats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from clipnav.sim.apartment.textures import save_png

Vec3 = tuple[float, float, float]
Mat3 = tuple[float, float, float, float, float, float, float, float, float]
"""Row-major 3x3 rotation; columns are the geom's local x, y, z axes in the parent frame."""

GROUP_STRUCTURE = 0
GROUP_FURNITURE = 1
GROUP_DECOR = 3


def num(v: float) -> str:
    """A number as MJCF text: up to 4 decimals, no trailing zeros, no negative zero."""
    text = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def nums(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(num(float(v)) for v in values)


def rot_z(yaw: float) -> Mat3:
    """Rotation about +z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


def rot_axes(x: Vec3, y: Vec3) -> Mat3:
    """Rotation whose local x and y axes point along ``x`` and ``y`` (z = x cross y)."""
    z = np.cross(x, y)
    m = np.column_stack([x, y, z])
    return tuple(float(v) for v in m.reshape(-1))  # type: ignore[return-value]


ROT_X_TO_Z: Mat3 = rot_axes((0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
"""Turns a cylinder/capsule (axis = local z) to lie along the parent's x axis."""
ROT_Y_TO_Z: Mat3 = rot_axes((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
"""Turns a cylinder/capsule to lie along the parent's y axis."""


def quat_of(m: Mat3) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(m, dtype=np.float64).reshape(3, 3)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    if q[0] < 0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q


@dataclass(frozen=True)
class Geom:
    """One MuJoCo geom. ``size`` is MuJoCo's (half-sizes; cylinder: radius, half-height).

    ``collide`` False writes contype=0 conaffinity=0 (visual only).
    """

    name: str
    type: str
    size: tuple[float, ...]
    pos: Vec3
    material: str
    group: int = GROUP_FURNITURE
    collide: bool = True
    rot: Mat3 | None = None

    def half_extents(self) -> np.ndarray:
        """(3,) half-extents of the geom's own bounding box in its local frame, metres."""
        s = self.size
        if self.type == "box" or self.type == "ellipsoid":
            return np.array(s[:3], dtype=np.float64)
        if self.type == "sphere":
            return np.array([s[0]] * 3, dtype=np.float64)
        if self.type == "cylinder":
            return np.array([s[0], s[0], s[1]], dtype=np.float64)
        if self.type == "capsule":
            return np.array([s[0], s[0], s[1] + s[0]], dtype=np.float64)
        raise ValueError(f"unsupported geom type {self.type!r}")

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of the axis-aligned box around the geom in the parent frame."""
        half = self.half_extents()
        if self.rot is not None:
            half = np.abs(np.asarray(self.rot).reshape(3, 3)) @ half
        c = np.asarray(self.pos, dtype=np.float64)
        return c - half, c + half

    def xml(self, indent: str) -> str:
        attrs = [
            f'name="{self.name}"',
            f'type="{self.type}"',
            f'size="{nums(self.size)}"',
            f'pos="{nums(self.pos)}"',
        ]
        if self.rot is not None:
            attrs.append(f'quat="{nums(quat_of(self.rot))}"')
        attrs.append(f'material="{self.material}"')
        attrs.append(f'group="{self.group}"')
        if not self.collide:
            attrs.append('contype="0" conaffinity="0"')
        return f"{indent}<geom {' '.join(attrs)}/>"


@dataclass(frozen=True)
class Body:
    """A static body at ``pos`` turned by ``yaw`` (radians) holding geoms in its frame."""

    name: str
    pos: Vec3
    yaw: float
    geoms: tuple[Geom, ...]

    def xml(self, indent: str) -> str:
        quat = quat_of(rot_z(self.yaw))
        lines = [f'{indent}<body name="{self.name}" pos="{nums(self.pos)}" quat="{nums(quat)}">']
        lines += [g.xml(indent + "  ") for g in self.geoms]
        lines.append(f"{indent}</body>")
        return "\n".join(lines)


@dataclass(frozen=True)
class Material:
    """A material; ``texture`` names a texture or is None for a plain colour.

    texrepeat with texuniform=True on a 2D texture: one repeat per ``2 / texrepeat`` metres
    (measured: MuJoCo maps a box's full extent ``2 * size`` to ``texrepeat * size`` repeats).
    """

    name: str
    rgba: tuple[float, float, float, float]
    texture: str | None = None
    texrepeat: tuple[float, float] = (1.0, 1.0)
    texuniform: bool = False
    specular: float = 0.1
    shininess: float = 0.1
    reflectance: float = 0.0
    emission: float = 0.0

    def xml(self) -> str:
        attrs = [f'name="{self.name}"', f'rgba="{nums(self.rgba)}"']
        if self.texture is not None:
            attrs.append(f'texture="{self.texture}"')
            attrs.append(f'texrepeat="{nums(self.texrepeat)}"')
            if self.texuniform:
                attrs.append('texuniform="true"')
        attrs.append(f'specular="{num(self.specular)}" shininess="{num(self.shininess)}"')
        if self.reflectance:
            attrs.append(f'reflectance="{num(self.reflectance)}"')
        if self.emission:
            attrs.append(f'emission="{num(self.emission)}"')
        return f"    <material {' '.join(attrs)}/>"


@dataclass
class AssetBook:
    """Textures (images waiting to be written) and materials, deduplicated by name."""

    images: dict[str, tuple[np.ndarray, str, str]] = field(default_factory=dict)
    materials: dict[str, Material] = field(default_factory=dict)

    def texture(self, name: str, image: np.ndarray, kind: str = "2d", extra: str = "") -> str:
        """Register an (H, W, 3) uint8 image as texture ``name`` of MuJoCo type ``kind``."""
        if name not in self.images:
            self.images[name] = (image, kind, extra)
        return name

    def material(self, mat: Material) -> str:
        old = self.materials.get(mat.name)
        if old is not None and old != mat:
            raise ValueError(f"material {mat.name!r} registered twice with different settings")
        self.materials[mat.name] = mat
        return mat.name

    def write_images(self, assets_dir: Path) -> None:
        assets_dir.mkdir(parents=True, exist_ok=True)
        for name, (image, _, _) in sorted(self.images.items()):
            save_png(image, assets_dir / f"{name}.png")

    def xml(self) -> str:
        lines = []
        for name, (_, kind, extra) in sorted(self.images.items()):
            more = f" {extra}" if extra else ""
            lines.append(f'    <texture name="{name}" type="{kind}" file="{name}.png"{more}/>')
        lines += [m.xml() for _, m in sorted(self.materials.items())]
        return "\n".join(lines)


@dataclass(frozen=True)
class Light:
    """A directional light (the OpenGL renderer ignores point lights); dir points along travel."""

    name: str
    dir: Vec3
    diffuse: float
    ambient: float = 0.0
    specular: float = 0.05

    def xml(self, indent: str) -> str:
        return (
            f'{indent}<light name="{self.name}" type="directional" dir="{nums(self.dir)}" '
            f'pos="0 0 3" diffuse="{nums((self.diffuse,) * 3)}" '
            f'ambient="{nums((self.ambient,) * 3)}" '
            f'specular="{nums((self.specular,) * 3)}" castshadow="false"/>'
        )
