"""Matterport3D ``.house`` files (``house_segmentations/<scan>.house``): levels, regions,
portals, panoramas, surfaces, categories, objects and segments.

Format (ASCII; first line ``ASCII 1.1``, then one whitespace-separated record a line;
trailing zeros are padding and may be missing). Z up, metres, the frame of the raw
Matterport mesh (habitat's ``.glb`` is ``(x, y, z)_habitat = (x, z, -y)_mp3d``)::

    H name label #images #panoramas #vertices #surfaces #segments #objects #categories
      #regions #portals #levels 0 0 0 0 0 xlo ylo zlo xhi yhi zhi 0 0 0 0 0
    L level_index #regions label px py pz xlo ylo zlo xhi yhi zhi 0 0 0 0 0
    R region_index level_index 0 0 label px py pz xlo ylo zlo xhi yhi zhi height 0 0 0 0
    P portal_index region0_index region1_index label xlo ylo zlo xhi yhi zhi 0 0 0 0
    P name panorama_index region_index 0 px py pz 0 0 0 0 0            (a panorama)
    S surface_index region_index 0 label px py pz nx ny nz xlo ylo zlo xhi yhi zhi 0 0 0 0 0
    V vertex_index surface_index label px py pz nx ny nz 0 0 0
    I image_index panorama_index name camera_index yaw_index e00..e33 i00..i22 w h px py pz ...
    C category_index category_mapping_index category_mapping_name mpcat40_index mpcat40_name ...
    O object_index region_index category_index px py pz a0x a0y a0z a1x a1y a1z r0 r1 r2 ...
    E segment_index object_index id area px py pz xlo ylo zlo xhi yhi zhi 0 0 0 0 0

Category names use ``#`` for spaces. An object's box has centre p, axes a0, a1 and
a2 = a0 x a1, half-sizes r0 r1 r2. This module has no mujoco dependency, so episode import
can use it before a scan is converted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from clipnav.sim.errors import ClipNavError

HEADER = "ASCII 1.1"

REGION_LABELS: dict[str, str] = {
    "a": "bathroom",
    "b": "bedroom",
    "c": "closet",
    "d": "dining room",
    "e": "entryway",
    "f": "family room",
    "g": "garage",
    "h": "hallway",
    "i": "library",
    "j": "laundry room",
    "k": "kitchen",
    "l": "living room",
    "m": "meeting room",
    "n": "lounge",
    "o": "office",
    "p": "porch",
    "r": "rec room",
    "s": "stairs",
    "t": "toilet",
    "u": "utility room",
    "v": "tv room",
    "w": "gym",
    "x": "outdoor",
    "y": "balcony",
    "z": "other room",
    "B": "bar",
    "C": "classroom",
    "D": "dining booth",
    "S": "spa",
    "Z": "junk",
    "-": "unlabeled room",
}
"""Matterport region label letter -> readable room type (FORMATS.md names, shortened:
"entryway/foyer" -> "entryway", "porch/terrace/deck" -> "porch")."""

ROOM_TYPE_OF_LABEL: dict[str, str] = {**REGION_LABELS, "t": "bathroom"}
"""Label letter -> clipnav room type: the ROOM_TYPES where one exists (a toilet room is a
bathroom), the readable Matterport name otherwise."""

STRUCTURAL_CATEGORIES: frozenset[str] = frozenset({"void", "wall", "floor", "ceiling", "unlabeled"})
"""mpcat40 names that are structure or nothing, not objects: the importer leaves them
out of scene.json (their triangles belong to the room) and episode import does not use
them as goal objects."""


class HouseError(ClipNavError):
    """A ``.house`` file is missing, malformed, or refers to records it does not have."""


Vec3 = tuple[float, float, float]
Box3 = tuple[Vec3, Vec3]
"""((xlo, ylo, zlo), (xhi, yhi, zhi)), metres."""


@dataclass(frozen=True)
class HouseLevel:
    index: int
    n_regions: int
    label: str
    position: Vec3
    bbox: Box3


@dataclass(frozen=True)
class HouseRegion:
    """A region (room); ``label`` is one letter of :data:`REGION_LABELS`; ``height`` m."""

    index: int
    level_index: int
    label: str
    position: Vec3
    bbox: Box3
    height: float

    @property
    def room_type(self) -> str:
        """clipnav room type (:data:`ROOM_TYPE_OF_LABEL`); unknown letters: "other room"."""
        return ROOM_TYPE_OF_LABEL.get(self.label, "other room")


@dataclass(frozen=True)
class HousePortal:
    index: int
    region0: int
    region1: int
    label: str
    bbox: Box3


@dataclass(frozen=True)
class HousePanorama:
    name: str
    index: int
    region_index: int
    position: Vec3


@dataclass(frozen=True)
class HouseSurface:
    index: int
    region_index: int
    label: str
    position: Vec3
    normal: Vec3
    bbox: Box3


@dataclass(frozen=True)
class HouseVertex:
    index: int
    surface_index: int
    label: str
    position: Vec3
    normal: Vec3


@dataclass(frozen=True)
class HouseCategory:
    """``mapping_name`` is the raw (specific) name, e.g. "kitchen cabinet"; mpcat40 is coarse."""

    index: int
    mapping_index: int
    mapping_name: str
    mpcat40_index: int
    mpcat40_name: str


@dataclass(frozen=True)
class HouseObject:
    """An oriented box: centre, unit axes a0, a1 (a2 = a0 x a1), half-sizes, metres."""

    index: int
    region_index: int
    category_index: int
    center: Vec3
    axis0: Vec3
    axis1: Vec3
    radii: Vec3

    @property
    def axes(self) -> np.ndarray:
        """(3, 3) rows a0, a1, a2 (normalised; a2 = a0 x a1)."""
        a0 = np.asarray(self.axis0, dtype=np.float64)
        a1 = np.asarray(self.axis1, dtype=np.float64)
        a0 = a0 / max(float(np.linalg.norm(a0)), 1e-12)
        a1 = a1 / max(float(np.linalg.norm(a1)), 1e-12)
        return np.stack([a0, a1, np.cross(a0, a1)])

    def corners(self) -> np.ndarray:
        """(8, 3) world corners of the box, metres."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return (signs * np.asarray(self.radii)) @ self.axes + np.asarray(self.center)

    def gravity_box(self) -> tuple[Vec3, Vec3, float]:
        """(position, full size, yaw): the box as clipnav's yaw-only box, metres/radians.

        The box axis closest to vertical is the height; yaw is the heading of the first
        of the other two (in a0, a1, a2 order), wrapped to [-pi, pi). Size is the extent
        of the corners in that yaw frame, exact for gravity-aligned boxes (Matterport's
        are) and enclosing otherwise.
        """
        axes = self.axes
        up = int(np.argmax(np.abs(axes[:, 2])))
        first = axes[[i for i in range(3) if i != up][0]]
        yaw = math.atan2(float(first[1]), float(first[0]))
        c, s = math.cos(yaw), math.sin(yaw)
        local = (self.corners() - np.asarray(self.center)) @ np.array(
            [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        )
        size = local.max(axis=0) - local.min(axis=0)
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        return self.center, (float(size[0]), float(size[1]), float(size[2])), yaw


@dataclass(frozen=True)
class HouseSegment:
    index: int
    object_index: int
    id: int
    area: float
    position: Vec3
    bbox: Box3


@dataclass(frozen=True)
class House:
    """Everything in a ``.house`` file except the image records (only counted)."""

    name: str
    label: str
    bbox: Box3
    levels: tuple[HouseLevel, ...]
    regions: tuple[HouseRegion, ...]
    portals: tuple[HousePortal, ...]
    panoramas: tuple[HousePanorama, ...]
    surfaces: tuple[HouseSurface, ...]
    vertices: tuple[HouseVertex, ...]
    categories: tuple[HouseCategory, ...]
    objects: tuple[HouseObject, ...]
    segments: tuple[HouseSegment, ...]
    n_images: int

    def region(self, index: int) -> HouseRegion:
        for r in self.regions:
            if r.index == index:
                return r
        raise HouseError(f"no region {index}; regions: {[r.index for r in self.regions]}")

    def object(self, index: int) -> HouseObject:
        for o in self.objects:
            if o.index == index:
                return o
        n = len(self.objects)
        raise HouseError(f"no object {index} in house {self.name!r} ({n} objects, 0..{n - 1})")

    def category(self, obj: HouseObject) -> HouseCategory | None:
        """The object's category, or None for ``category_index`` -1 (uncategorised)."""
        for c in self.categories:
            if c.index == obj.category_index:
                return c
        return None

    def category_name(self, obj: HouseObject) -> str:
        """Raw category name ("kitchen cabinet"), else the mpcat40 name, else "object"."""
        cat = self.category(obj)
        if cat is None:
            return "object"
        return cat.mapping_name or cat.mpcat40_name or "object"

    def is_structural(self, obj: HouseObject) -> bool:
        """Walls, floors, ceilings, void and unlabeled (mpcat40), or no category at all."""
        cat = self.category(obj)
        return cat is None or cat.mpcat40_name in STRUCTURAL_CATEGORIES

    def region_polygon(self, region: HouseRegion) -> np.ndarray:
        """(N, 2) counter-clockwise floor outline of a region, metres: the vertices of its
        upward-facing surface (S/V records) when there is one, else its bbox rectangle."""
        floors = [
            s.index for s in self.surfaces if s.region_index == region.index and s.normal[2] > 0.9
        ]
        pts = np.zeros((0, 2))
        if floors:
            pts = np.array([v.position[:2] for v in self.vertices if v.surface_index == floors[0]])
        if len(pts) < 3:
            (x0, y0, _), (x1, y1, _) = region.bbox
            pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
        x, y = pts[:, 0], pts[:, 1]
        signed = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0
        return pts[::-1].copy() if signed < 0 else pts

    @property
    def extent(self) -> Box3:
        """The H record's bbox, or (if it is all zeros) the union of region and object boxes."""
        lo, hi = self.bbox
        if any(v != 0.0 for v in (*lo, *hi)):
            return self.bbox
        boxes = [r.bbox for r in self.regions] + [
            (tuple(o.corners().min(axis=0)), tuple(o.corners().max(axis=0))) for o in self.objects
        ]
        if not boxes:
            return self.bbox
        arr = np.array([[*b[0], *b[1]] for b in boxes], dtype=np.float64)
        low, high = arr[:, :3].min(axis=0), arr[:, 3:].max(axis=0)
        return (
            (float(low[0]), float(low[1]), float(low[2])),
            (float(high[0]), float(high[1]), float(high[2])),
        )


def room_id(region_index: int) -> str:
    """scene.json room id of a region: ``room_<region_index>``."""
    return f"room_{region_index}"


def object_id(object_index: int) -> str:
    """scene.json object id of a .house object: ``obj_<object_index>`` (REVERIE's objId)."""
    return f"obj_{object_index}"


# ----------------------------------------------------------------------------- parsing

_MIN_FIELDS = {"H": 24, "L": 13, "R": 16, "S": 17, "V": 10, "I": 36, "C": 6, "O": 16, "E": 14}
"""Tokens (record letter included) up to the last meaningful field; padding may be absent."""


class _Line:
    """One record's tokens with typed accessors that name the file and line on failure."""

    def __init__(self, source: str, number: int, tokens: list[str]) -> None:
        self.source, self.line_number, self.tokens = source, number, tokens

    def error(self, what: str) -> HouseError:
        return HouseError(
            f"{self.source}:{self.line_number}: {what}: {' '.join(self.tokens)[:120]!r}"
        )

    def integer(self, i: int) -> int:
        try:
            return int(self.tokens[i])
        except (ValueError, IndexError):
            raise self.error(f"field {i} of {self.tokens[0]} record is not an integer") from None

    def number(self, i: int) -> float:
        try:
            value = float(self.tokens[i])
        except (ValueError, IndexError):
            raise self.error(f"field {i} of {self.tokens[0]} record is not a number") from None
        if not math.isfinite(value):
            raise self.error(f"field {i} of {self.tokens[0]} record is not finite")
        return value

    def vec(self, i: int) -> Vec3:
        return (self.number(i), self.number(i + 1), self.number(i + 2))

    def box(self, i: int) -> Box3:
        return (self.vec(i), self.vec(i + 3))

    def text(self, i: int) -> str:
        return self.tokens[i].replace("#", " ")


def _is_int(token: str) -> bool:
    try:
        int(token)
    except ValueError:
        return False
    return True


def parse_house(text: str, source: str = "<house>") -> House:
    """Parse the text of a ``.house`` file; :class:`HouseError` names the line at fault."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise HouseError(
            f"{source} is not a Matterport .house file: first line is {first!r}, "
            f"expected {HEADER!r}"
        )
    out: dict[str, list[object]] = {k: [] for k in "HLRPQSVICOE"}
    n_images = 0
    for number, raw in enumerate(lines[1:], start=2):
        tokens = raw.split()
        if not tokens:
            continue
        line = _Line(source, number, tokens)
        kind = tokens[0]
        if kind == "P":
            # A portal has an integer index and >= 11 fields; a panorama starts with its name.
            kind = "P" if len(tokens) >= 11 and all(map(_is_int, tokens[1:4])) else "Q"
            if kind == "Q" and len(tokens) < 8:
                raise line.error(f"P (panorama) record needs >= 8 fields, got {len(tokens)}")
        elif kind in _MIN_FIELDS and len(tokens) < _MIN_FIELDS[kind]:
            raise line.error(
                f"{kind} record needs >= {_MIN_FIELDS[kind]} fields, got {len(tokens)}"
            )
        parser = _PARSERS.get(kind)
        if parser is None:
            raise line.error(f"unknown record type {kind!r} (known: H L R P S V I C O E)")
        if kind == "I":
            n_images += 1
            continue
        out[kind].append(parser(line))
    if len(out["H"]) != 1:
        raise HouseError(f"{source}: expected exactly one H record, found {len(out['H'])}")
    header = cast(_Header, out["H"][0])
    counts = {
        "images": n_images,
        "panoramas": len(out["Q"]),
        "vertices": len(out["V"]),
        "surfaces": len(out["S"]),
        "segments": len(out["E"]),
        "objects": len(out["O"]),
        "categories": len(out["C"]),
        "regions": len(out["R"]),
        "portals": len(out["P"]),
        "levels": len(out["L"]),
    }
    for key, found in counts.items():
        if header.counts[key] != found:
            raise HouseError(
                f"{source}: the H record announces {header.counts[key]} {key} but the file has "
                f"{found} (truncated or edited?)"
            )
    return House(
        name=header.name,
        label=header.label,
        bbox=header.bbox,
        levels=tuple(out["L"]),  # type: ignore[arg-type]
        regions=tuple(out["R"]),  # type: ignore[arg-type]
        portals=tuple(out["P"]),  # type: ignore[arg-type]
        panoramas=tuple(out["Q"]),  # type: ignore[arg-type]
        surfaces=tuple(out["S"]),  # type: ignore[arg-type]
        vertices=tuple(out["V"]),  # type: ignore[arg-type]
        categories=tuple(out["C"]),  # type: ignore[arg-type]
        objects=tuple(out["O"]),  # type: ignore[arg-type]
        segments=tuple(out["E"]),  # type: ignore[arg-type]
        n_images=n_images,
    )


def load_house(path: Path | str) -> House:
    """Read and parse a ``.house`` file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise HouseError(f"no .house file at {path}") from None
    except OSError as exc:
        raise HouseError(f"cannot read {path}: {exc}") from exc
    return parse_house(text, source=str(path))


@dataclass(frozen=True)
class _Header:
    name: str
    label: str
    counts: dict[str, int]
    bbox: Box3


_COUNT_KEYS = (
    "images",
    "panoramas",
    "vertices",
    "surfaces",
    "segments",
    "objects",
    "categories",
    "regions",
    "portals",
    "levels",
)


def _header(t: _Line) -> _Header:
    counts = {k: t.integer(3 + i) for i, k in enumerate(_COUNT_KEYS)}
    return _Header(name=t.tokens[1], label=t.tokens[2], counts=counts, bbox=t.box(18))


_PARSERS: dict[str, Callable[[_Line], object]] = {
    "H": _header,
    "L": lambda t: HouseLevel(t.integer(1), t.integer(2), t.tokens[3], t.vec(4), t.box(7)),
    "R": lambda t: HouseRegion(
        t.integer(1), t.integer(2), t.tokens[5], t.vec(6), t.box(9), t.number(15)
    ),
    "P": lambda t: HousePortal(t.integer(1), t.integer(2), t.integer(3), t.text(4), t.box(5)),
    "Q": lambda t: HousePanorama(t.tokens[1], t.integer(2), t.integer(3), t.vec(5)),
    "S": lambda t: HouseSurface(
        t.integer(1), t.integer(2), t.tokens[4], t.vec(5), t.vec(8), t.box(11)
    ),
    "V": lambda t: HouseVertex(t.integer(1), t.integer(2), t.tokens[3], t.vec(4), t.vec(7)),
    "I": lambda t: None,
    "C": lambda t: HouseCategory(t.integer(1), t.integer(2), t.text(3), t.integer(4), t.text(5)),
    "O": lambda t: HouseObject(
        t.integer(1), t.integer(2), t.integer(3), t.vec(4), t.vec(7), t.vec(10), t.vec(13)
    ),
    "E": lambda t: HouseSegment(
        t.integer(1), t.integer(2), t.integer(3), t.number(4), t.vec(5), t.box(8)
    ),
}
