"""Style families: palettes, surface finishes and furniture variants.

Style "A" is light Scandinavian (oak, white and grey walls, pale fabrics, square tiles,
slim legs); style "B" is warm classic (walnut parquet, beige/olive/terracotta walls,
checker and brick-bond tiles, rolled sofa arms, panelled wardrobes, turned legs). A benchmark
can train on one family and test on the other as an unseen style.
"""

from __future__ import annotations

from dataclasses import dataclass

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Colour:
    """A named colour: ``rgb`` in [0, 1] and the plain colour words a person would use."""

    name: str
    rgb: RGB
    words: tuple[str, ...]


_COLOURS = (
    Colour("white", (0.93, 0.93, 0.91), ("white",)),
    Colour("offwhite", (0.95, 0.92, 0.85), ("white",)),
    Colour("lightgrey", (0.75, 0.76, 0.77), ("grey",)),
    Colour("grey", (0.55, 0.56, 0.58), ("grey",)),
    Colour("charcoal", (0.28, 0.29, 0.31), ("grey",)),
    Colour("black", (0.09, 0.09, 0.1), ("black",)),
    Colour("beige", (0.86, 0.78, 0.64), ("beige",)),
    Colour("sand", (0.80, 0.70, 0.55), ("beige",)),
    Colour("oak", (0.86, 0.68, 0.47), ("brown",)),
    Colour("birch", (0.93, 0.82, 0.65), ("beige",)),
    Colour("walnut", (0.50, 0.33, 0.22), ("brown",)),
    Colour("mahogany", (0.45, 0.22, 0.16), ("brown",)),
    Colour("brown", (0.45, 0.3, 0.2), ("brown",)),
    Colour("navy", (0.18, 0.25, 0.45), ("blue",)),
    Colour("blue", (0.3, 0.45, 0.7), ("blue",)),
    Colour("paleblue", (0.78, 0.85, 0.9), ("blue",)),
    Colour("sage", (0.6, 0.68, 0.55), ("green",)),
    Colour("green", (0.25, 0.45, 0.3), ("green",)),
    Colour("olive", (0.62, 0.62, 0.42), ("green",)),
    Colour("mustard", (0.85, 0.65, 0.2), ("yellow",)),
    Colour("yellow", (0.95, 0.85, 0.4), ("yellow",)),
    Colour("terracotta", (0.78, 0.45, 0.32), ("orange",)),
    Colour("orange", (0.9, 0.5, 0.2), ("orange",)),
    Colour("red", (0.7, 0.15, 0.15), ("red",)),
    Colour("burgundy", (0.48, 0.14, 0.18), ("red",)),
    Colour("pink", (0.9, 0.7, 0.72), ("pink",)),
    Colour("steel", (0.78, 0.79, 0.8), ("silver",)),
    Colour("brass", (0.8, 0.65, 0.3), ("gold",)),
    Colour("cream", (0.96, 0.93, 0.82), ("white",)),
)
COLOURS: dict[str, Colour] = {c.name: c for c in _COLOURS}


@dataclass(frozen=True)
class Style:
    """Everything that differs between style families (colour names refer to COLOURS)."""

    name: str
    paints: tuple[str, ...]
    """Wall paint colours for living rooms, bedrooms, offices, dining rooms and halls."""
    woods: tuple[str, ...]
    """Furniture wood tints."""
    fabrics: tuple[str, ...]
    """Sofa, chair and bedding colours."""
    accents: tuple[str, ...]
    """Small things: vases, lamp shades, cushions, pots."""
    floor_wood: RGB
    parquet: bool
    kitchen_tiles: tuple[RGB, ...]
    kitchen_pattern: str
    bath_floor: tuple[RGB, ...]
    bath_floor_pattern: str
    bath_wall: tuple[RGB, ...]
    bath_wall_pattern: str
    carpets: tuple[str, ...]
    """Bedroom carpet colours (a bedroom has a wood floor or a carpet)."""
    appliance: str
    """Fridge and stove body colour."""
    counter_top: str
    slim_legs: bool
    """True: thin cylinder legs; False: turned (capsule) legs with rounded parts."""
    rolled_arms: bool
    panelled: bool
    """Wardrobe and cabinet fronts with raised panels (B) rather than flat slabs (A)."""
    brass: bool
    """Brass fittings (handles, taps, mirror frames, lamp metal) rather than steel (A)."""
    wood_trim: bool
    """Wooden doors, door trims and window frames (B) rather than painted white (A)."""
    classic: bool
    """Classic details (B): tall headboards, cream bedding, wooden kitchen fronts, round
    pendant shades, upholstered dining chairs, warm towel and pot colours."""
    sky: RGB

    @property
    def fittings(self) -> str:
        """The metal of handles, knobs and taps: "brass" or "steel"."""
        return "brass" if self.brass else "steel"


STYLES: dict[str, Style] = {
    "A": Style(
        name="A",
        paints=("white", "white", "lightgrey", "paleblue", "offwhite", "sage"),
        woods=("oak", "birch"),
        fabrics=("lightgrey", "grey", "charcoal", "navy", "sage", "mustard", "beige"),
        accents=("mustard", "navy", "sage", "white", "terracotta"),
        floor_wood=(0.84, 0.68, 0.5),
        parquet=False,
        kitchen_tiles=((0.62, 0.63, 0.64), (0.6, 0.61, 0.62)),
        kitchen_pattern="grid",
        bath_floor=((0.55, 0.56, 0.58), (0.52, 0.53, 0.55)),
        bath_floor_pattern="grid",
        bath_wall=((0.95, 0.95, 0.95), (0.92, 0.93, 0.94)),
        bath_wall_pattern="grid",
        carpets=("lightgrey", "beige", "paleblue"),
        appliance="steel",
        counter_top="white",
        slim_legs=True,
        rolled_arms=False,
        panelled=False,
        brass=False,
        wood_trim=False,
        classic=False,
        sky=(0.55, 0.74, 0.95),
    ),
    "B": Style(
        name="B",
        paints=("beige", "cream", "olive", "terracotta", "pink", "sand"),
        woods=("walnut", "mahogany", "brown"),
        fabrics=("burgundy", "green", "brown", "mustard", "navy", "beige", "red"),
        accents=("brass", "green", "burgundy", "cream", "blue"),
        floor_wood=(0.55, 0.37, 0.24),
        parquet=True,
        kitchen_tiles=((0.92, 0.9, 0.86), (0.12, 0.12, 0.13)),
        kitchen_pattern="checker",
        bath_floor=((0.72, 0.42, 0.3), (0.68, 0.4, 0.28)),
        bath_floor_pattern="grid",
        bath_wall=((0.42, 0.6, 0.55), (0.45, 0.63, 0.58)),
        bath_wall_pattern="offset",
        carpets=("burgundy", "beige", "green"),
        appliance="cream",
        counter_top="charcoal",
        slim_legs=False,
        rolled_arms=True,
        panelled=True,
        brass=True,
        wood_trim=True,
        classic=True,
        sky=(0.62, 0.76, 0.92),
    ),
}


def style_names() -> tuple[str, ...]:
    return tuple(sorted(STYLES))
