"""Randomised appearance: a style family's layout with colours drawn at random, and
optionally its furniture variants too.

Training data for a learned grounder needs appearance variety, or the grounder learns one
style's wall, floor and tile colours as the room signal. ``randomized_style`` keeps the base
style's name and redraws every colour and surface from the full colour table
(:data:`COLOURS`) and every tile pattern :func:`sim.apartment.textures.tiles` knows
(``appearance="random"``: the furniture geometry stays the family's, each tile of a pair
any colour). With ``variants`` (``appearance="varied"``) it also draws each
furniture-variant flag of :class:`~sim.apartment.styles.Style` (legs, sofa arms, panelled
fronts, fittings, wooden trim, classic details) with even odds, and tile pairs are mostly
one colour and a near shade of it, as real tiling is. Object colour words still follow the
colour actually drawn, so captions stay true.

Opt-in only: default apartments never call this. It draws from its own generator, seeded
from the apartment seed, so a seed gives the same randomised apartment every time.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from clipnav.sim.apartment.styles import COLOURS, RGB, Style

TILE_PATTERNS: tuple[str, ...] = ("grid", "checker", "offset")
CONTRAST_TILES = 0.25
"""Chance that a tile pair is two independent colours rather than a colour and its shade."""
VARIANT_FLAGS: tuple[str, ...] = (
    "slim_legs",
    "rolled_arms",
    "panelled",
    "brass",
    "wood_trim",
    "classic",
)
APPEARANCE_STREAM = 0xA44E
"""Second word of the appearance generator's seed, ``PCG64([seed, APPEARANCE_STREAM])``."""


def appearance_rng(seed: int) -> np.random.Generator:
    """The generator of ``randomized_style`` for an apartment seed (independent of the plan's)."""
    return np.random.Generator(np.random.PCG64([seed, APPEARANCE_STREAM]))


def _names(rng: np.random.Generator, k: int) -> tuple[str, ...]:
    names = sorted(COLOURS)
    return tuple(names[int(i)] for i in rng.integers(0, len(names), k))


def _rgb(rng: np.random.Generator) -> RGB:
    """A colour of the table with a little brightness jitter (surfaces carry no words)."""
    base = COLOURS[_names(rng, 1)[0]].rgb
    f = float(rng.uniform(0.85, 1.1))
    r, g, b = (min(1.0, max(0.0, c * f)) for c in base)
    return (round(r, 4), round(g, 4), round(b, 4))


def _tile_pair(rng: np.random.Generator) -> tuple[RGB, RGB]:
    """Two tile colours: a colour and a near shade of it, or (CONTRAST_TILES) two colours."""
    first = _rgb(rng)
    if rng.random() < CONTRAST_TILES:
        return first, _rgb(rng)
    f = float(rng.uniform(0.94, 1.04))
    r, g, b = (round(min(1.0, c * f), 4) for c in first)
    return first, (r, g, b)


def _pattern(rng: np.random.Generator) -> str:
    return TILE_PATTERNS[int(rng.integers(0, len(TILE_PATTERNS)))]


def randomized_style(base: Style, rng: np.random.Generator, variants: bool = False) -> Style:
    """``base`` with paints, woods, fabrics, accents, carpets, floor, tiles, appliance,
    counter top and sky redrawn from ``rng`` (and, with ``variants``, the furniture-variant
    flags; tile pairs of near shades); name kept."""

    def tiles() -> tuple[RGB, RGB]:
        return _tile_pair(rng) if variants else (_rgb(rng), _rgb(rng))

    style = replace(
        base,
        paints=_names(rng, 6),
        woods=_names(rng, 2),
        fabrics=_names(rng, 7),
        accents=_names(rng, 5),
        floor_wood=_rgb(rng),
        parquet=bool(rng.random() < 0.5),
        kitchen_tiles=tiles(),
        kitchen_pattern=_pattern(rng),
        bath_floor=tiles(),
        bath_floor_pattern=_pattern(rng),
        bath_wall=tiles(),
        bath_wall_pattern=_pattern(rng),
        carpets=_names(rng, 3),
        appliance=("steel", "white", "cream", "black", "charcoal")[int(rng.integers(0, 5))],
        counter_top=_names(rng, 1)[0],
        sky=_rgb(rng),
    )
    if not variants:
        return style

    def flag() -> bool:
        return bool(rng.random() < 0.5)

    # drawn in VARIANT_FLAGS order (keyword arguments evaluate left to right)
    return replace(
        style,
        slim_legs=flag(),
        rolled_arms=flag(),
        panelled=flag(),
        brass=flag(),
        wood_trim=flag(),
        classic=flag(),
    )
