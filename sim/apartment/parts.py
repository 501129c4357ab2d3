"""Building blocks for furniture: a model is a list of primitive parts in its own frame.

Object frame: origin on the floor at the centre of the footprint, x across the width,
y across the depth with the object's front facing +y, z up; metres. Builders take a
:class:`Kit` (palette, style, random generator) and return a :class:`Model`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from clipnav.sim.apartment.materials import Palette
from clipnav.sim.apartment.mjcf import GROUP_FURNITURE, ROT_X_TO_Z, ROT_Y_TO_Z, Geom, Mat3, Vec3
from clipnav.sim.apartment.styles import Style

ROD = 0.035
"""Metres: cylinders and capsules thinner than this radius are drawn as square rods."""


@dataclass
class Model:
    """Parts of one object (names without the object id) and what the scene says about it.

    ``footprint`` (w, d) is the floor area it blocks, centred on the origin; (0, 0) for
    things that stand on others or hang on walls. ``colors`` are true colour words.
    """

    category: str
    parts: list[Geom] = field(default_factory=list)
    colors: tuple[str, ...] = ()
    footprint: tuple[float, float] = (0.0, 0.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of the union of the parts' boxes in the object frame, metres."""
        los, his = zip(*(g.aabb() for g in self.parts), strict=True)
        return np.min(los, axis=0), np.max(his, axis=0)

    def shifted(self, dz: float) -> Model:
        """The same model raised by ``dz`` metres (to stand on a table or a bed)."""
        parts = [
            Geom(
                g.name,
                g.type,
                g.size,
                (g.pos[0], g.pos[1], g.pos[2] + dz),
                g.material,
                g.group,
                g.collide,
                g.rot,
            )
            for g in self.parts
        ]
        return Model(self.category, parts, self.colors, self.footprint)


class Kit:
    """Palette + style + rng, with helpers that append parts to a model."""

    def __init__(self, palette: Palette, rng: np.random.Generator) -> None:
        self.p = palette
        self.style: Style = palette.style
        self.rng = rng

    def u(self, lo: float, hi: float) -> float:
        """Uniform in [lo, hi] rounded to centimetres."""
        return round(float(self.rng.uniform(lo, hi)), 2)

    def pick(self, options: tuple[str, ...] | list[str]) -> str:
        return str(options[int(self.rng.integers(0, len(options)))])

    @staticmethod
    def box(
        m: Model,
        name: str,
        c: Vec3,
        half: Vec3,
        mat: str,
        collide: bool = True,
        rot: Mat3 | None = None,
    ) -> None:
        m.parts.append(Geom(name, "box", half, c, mat, GROUP_FURNITURE, collide, rot))

    @staticmethod
    def span(m: Model, name: str, lo: Vec3, hi: Vec3, mat: str, collide: bool = True) -> None:
        """An axis-aligned box between corners ``lo`` and ``hi``."""
        c = tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
        half = tuple((b - a) / 2 for a, b in zip(lo, hi, strict=True))
        m.parts.append(Geom(name, "box", half, c, mat, GROUP_FURNITURE, collide))  # type: ignore[arg-type]

    @staticmethod
    def _rod(m: Model, name: str, c: Vec3, r: float, half_h: float, mat: str, axis: str,
             collide: bool) -> None:  # fmt: skip
        half = {"z": (r, r, half_h), "x": (half_h, r, r), "y": (r, half_h, r)}[axis]
        m.parts.append(Geom(name, "box", half, c, mat, GROUP_FURNITURE, collide))

    @classmethod
    def cyl(
        cls,
        m: Model,
        name: str,
        c: Vec3,
        r: float,
        half_h: float,
        mat: str,
        axis: str = "z",
        collide: bool = True,
    ) -> None:
        """A cylinder along ``axis``; thinner than ``ROD`` it is drawn as a square rod
        (a curved primitive costs ~10 boxes in software rendering)."""
        if r < ROD:
            cls._rod(m, name, c, r * 0.9, half_h, mat, axis, collide)
            return
        rot = {"z": None, "x": ROT_X_TO_Z, "y": ROT_Y_TO_Z}[axis]
        m.parts.append(Geom(name, "cylinder", (r, half_h), c, mat, GROUP_FURNITURE, collide, rot))

    @classmethod
    def capsule(
        cls,
        m: Model,
        name: str,
        c: Vec3,
        r: float,
        half_h: float,
        mat: str,
        axis: str = "z",
        collide: bool = True,
    ) -> None:
        if r < ROD:
            cls._rod(m, name, c, r * 0.9, half_h + r, mat, axis, collide)
            return
        rot = {"z": None, "x": ROT_X_TO_Z, "y": ROT_Y_TO_Z}[axis]
        m.parts.append(Geom(name, "capsule", (r, half_h), c, mat, GROUP_FURNITURE, collide, rot))

    @staticmethod
    def ellipsoid(m: Model, name: str, c: Vec3, half: Vec3, mat: str, collide: bool = True) -> None:
        m.parts.append(Geom(name, "ellipsoid", half, c, mat, GROUP_FURNITURE, collide))

    def legs(
        self,
        m: Model,
        w: float,
        d: float,
        h: float,
        mat: str,
        inset: float = 0.05,
        radius: float = 0.02,
    ) -> None:
        """Four square legs from the floor to ``h`` at the corners of a w x d rectangle
        (boxes: a cylinder costs several times a box to render in software)."""
        xs, ys = (-w / 2 + inset, w / 2 - inset), (-d / 2 + inset, d / 2 - inset)
        r = radius * (0.9 if self.style.slim_legs else 1.5)
        for i, (x, y) in enumerate((x, y) for x in xs for y in ys):
            self.span(m, f"leg_{i}", (x - r, y - r, 0.0), (x + r, y + r, h), mat)
