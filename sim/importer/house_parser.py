"""The Matterport3D ``.house`` file format, parsed into :class:`~sim.importer.house.House`.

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
a2 = a0 x a1, half-sizes r0 r1 r2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from clipnav.sim.importer.house import (
    Box3,
    House,
    HouseCategory,
    HouseError,
    HouseLevel,
    HouseObject,
    HousePanorama,
    HousePortal,
    HouseRegion,
    HouseSegment,
    HouseSurface,
    HouseVertex,
    Vec3,
)

HEADER = "ASCII 1.1"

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
