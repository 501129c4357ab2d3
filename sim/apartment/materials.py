"""The materials of one apartment: textures made once from the style and seed, then
materials named by finish and colour (``fabric_navy``, ``wood_oak``) with their colour words.

Finishes use MuJoCo's texture mappings as they behave on boxes: "cube" textures put the
whole image on every face (furniture parts), "2d" textures with ``texuniform`` tile in
metres across a box's local x-y face (floors, and walls, which are boxes turned so their
large faces are local z). Neutral textures are tinted by the material colour.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from clipnav.sim.apartment import textures as tx
from clipnav.sim.apartment.mjcf import AssetBook, Material
from clipnav.sim.apartment.styles import COLOURS, Style

FLOOR_TYPES_WOOD = ("living room", "dining room", "office", "hallway")


def _repeat(period: float) -> tuple[float, float]:
    """texrepeat giving one texture repeat per ``period`` metres on a uniform 2D mapping."""
    return (2.0 / period, 2.0 / period)


class Palette:
    """Creates and names the materials of one apartment; remembers their colour words."""

    def __init__(self, style: Style, rng: np.random.Generator) -> None:
        self.style = style
        self.rng = rng
        self.book = AssetBook()
        self.words: dict[str, tuple[str, ...]] = {}
        b, s = self.book, style
        b.texture("wood", tx.wood_grain(rng), "cube")
        b.texture("fabric", tx.fabric(rng), "cube")
        b.texture("carpet", tx.carpet(rng), "2d")
        b.texture("metal", tx.brushed_metal(rng), "cube")
        b.texture("stone", tx.marble(rng), "cube")
        b.texture("leaves", tx.leaves(rng), "cube")
        b.texture("screen", tx.screen(rng), "cube")
        b.texture("mirror", tx.mirror(), "cube")
        b.texture(
            "floor_wood",
            tx.planks(rng, s.floor_wood, rows=4 if s.parquet else 8, parquet=s.parquet),
            "2d",
        )
        b.texture(
            "floor_kitchen",
            tx.tiles(rng, s.kitchen_tiles, (0.35, 0.35, 0.35), pattern=s.kitchen_pattern, count=2),
            "2d",
        )
        b.texture(
            "floor_bath",
            tx.tiles(rng, s.bath_floor, (0.3, 0.3, 0.3), count=4, pattern=s.bath_floor_pattern),
            "2d",
        )
        b.texture(
            "wall_bath",
            tx.tiles(rng, s.bath_wall, (0.7, 0.7, 0.7), count=8, pattern=s.bath_wall_pattern),
            "2d",
        )
        book_palette = tuple(
            COLOURS[c].rgb
            for c in ("red", "navy", "green", "mustard", "cream", "brown", "blue", "charcoal")
        )
        b.texture("books", tx.book_spines(rng, book_palette), "cube")
        b.texture("rug", tx.carpet(rng, 128), "2d")
        for k in range(3):
            art = tuple(
                COLOURS[c].rgb for c in rng.permutation(list(s.accents) + list(s.fabrics))[:5]
            )
            b.texture(f"art{k}", tx.artwork(rng, art), "cube")
        b.texture(
            "sky", tx.skybox(rng, 128, s.sky), "skybox", 'gridsize="3 4" gridlayout=".U..LFRB.D.."'
        )

    def _add(self, name: str, words: tuple[str, ...], **kwargs: object) -> str:
        """Register a material; the same name with other settings gets a numbered variant."""
        base = name
        for k in range(100):
            mat = Material(name=name, **kwargs)  # type: ignore[arg-type]
            old = self.book.materials.get(name)
            if old is None or old == mat:
                self.words[name] = words
                return self.book.material(mat)
            name = f"{base}_{k + 1}"
        raise ValueError(f"too many variants of material {base!r}")

    def _colour(self, colour: str) -> tuple[tuple[float, float, float, float], tuple[str, ...]]:
        c = COLOURS[colour]
        return (*c.rgb, 1.0), c.words

    def plain(self, colour: str, specular: float = 0.15, shininess: float = 0.2) -> str:
        rgba, words = self._colour(colour)
        return self._add(
            f"plain_{colour}", words, rgba=rgba, specular=specular, shininess=shininess
        )

    def finish(self, texture: str, colour: str, specular: float = 0.08) -> str:
        """A cube-textured finish (wood, fabric, metal, stone) tinted by ``colour``."""
        rgba, words = self._colour(colour)
        return self._add(
            f"{texture}_{colour}", words, rgba=rgba, texture=texture, specular=specular
        )

    def wood(self, colour: str) -> str:
        return self.finish("wood", colour, 0.12)

    def fabric(self, colour: str) -> str:
        return self.finish("fabric", colour, 0.02)

    def metal(self, colour: str = "steel") -> str:
        rgba, words = self._colour(colour)
        return self._add(
            f"metal_{colour}", words, rgba=rgba, texture="metal", specular=0.5, shininess=0.6
        )

    def glow(self, colour: str, emission: float = 0.8) -> str:
        """Lamp shades and bulbs: emissive so they read as lit."""
        rgba, words = self._colour(colour)
        return self._add(f"glow_{colour}", words, rgba=rgba, emission=emission, specular=0.0)

    def special(self, name: str) -> str:
        """Fixed finishes: leaves, books, screen, glass, mirror, art*, rug_* and the like."""
        fixed: dict[
            str, tuple[tuple[float, float, float, float], tuple[str, ...], dict[str, Any]]
        ] = {
            "leaves": ((1.0, 1.0, 1.0, 1.0), ("green",), {"texture": "leaves", "specular": 0.05}),
            "books": ((1.0, 1.0, 1.0, 1.0), (), {"texture": "books", "specular": 0.05}),
            "screen": ((1.0, 1.0, 1.0, 1.0), ("black",), {"texture": "screen", "emission": 0.7}),
            "glass": ((0.75, 0.87, 0.95, 0.22), (), {"specular": 0.6, "shininess": 0.9}),
            "shower_glass": ((0.8, 0.9, 0.95, 0.3), (), {"specular": 0.6, "shininess": 0.9}),
            "mirror": (
                (1.0, 1.0, 1.0, 1.0),
                ("silver",),
                {"texture": "mirror", "specular": 0.6, "shininess": 0.9, "emission": 0.15},
            ),
            "ceiling": (
                (0.97, 0.97, 0.96, 1.0),
                ("white",),
                {"emission": 0.45},
            ),
            "ceiling_lamp": ((1.0, 0.97, 0.9, 1.0), ("white",), {"emission": 1.0}),
            "water": ((0.55, 0.7, 0.8, 1.0), (), {"specular": 0.8, "shininess": 0.9}),
            "soil": ((0.3, 0.22, 0.15, 1.0), ("brown",), {}),
        }
        if name.startswith("art"):
            return self._add(name, (), rgba=(1.0, 1.0, 1.0, 1.0), texture=name, specular=0.05)
        rgba, words, extra = fixed[name]
        return self._add(name, words, rgba=rgba, **extra)

    def rug(self, colour: str) -> str:
        rgba, words = self._colour(colour)
        return self._add(f"rug_{colour}", words, rgba=rgba, texture="rug", specular=0.0)

    def wall(self, room_type: str, paint: str) -> str:
        """Material of a room's inside wall faces: tiles in bathrooms, paint elsewhere."""
        if room_type == "bathroom":
            return self._add(
                "wall_bath",
                (),
                rgba=(1.0, 1.0, 1.0, 1.0),
                texture="wall_bath",
                texuniform=True,
                texrepeat=_repeat(1.2),
                specular=0.3,
            )
        rgba, words = self._colour(paint)
        # Plain paint: texture sampling is the main cost of software rendering, and walls
        # and ceilings fill most pixels.
        return self._add(
            f"paint_{paint}",
            words,
            rgba=rgba,
            specular=0.05,
        )

    def floor(self, room_type: str, carpet: str | None) -> str:
        """Floor material by room type; ``carpet`` (a colour) for carpeted bedrooms."""
        if room_type == "kitchen":
            return self._add(
                "floor_kitchen",
                (),
                rgba=(1, 1, 1, 1),
                texture="floor_kitchen",
                texuniform=True,
                texrepeat=_repeat(1.2),
                specular=0.25,
            )
        if room_type == "bathroom":
            return self._add(
                "floor_bath",
                (),
                rgba=(1, 1, 1, 1),
                texture="floor_bath",
                texuniform=True,
                texrepeat=_repeat(1.2),
                specular=0.25,
            )
        if carpet is not None:
            rgba, words = self._colour(carpet)
            return self._add(
                f"carpet_{carpet}",
                words,
                rgba=rgba,
                texture="carpet",
                texuniform=True,
                texrepeat=_repeat(0.8),
                specular=0.0,
            )
        return self._add(
            "floor_wood",
            (),
            rgba=(1, 1, 1, 1),
            texture="floor_wood",
            texuniform=True,
            texrepeat=_repeat(0.8 if self.style.parquet else 1.6),
            specular=0.15,
        )
