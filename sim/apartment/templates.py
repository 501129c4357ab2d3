"""Random floor plans from two templates, before naming: corridor flats and open-plan flats.

``corridor``: a day zone (living room with kitchen, optionally dining, at one end) beside a
night zone where bedrooms, bathrooms and an office line both sides of a hallway.
``open_plan``: the living room is the hub: a strip of kitchen and private rooms along it,
each opening into it. A master bedroom may get an en-suite bathroom cut from its outer
corner, which turns the bedroom into an L-shape. Plans are built in a canonical frame and
then turned by one of the 8 symmetries of the footprint, so layouts vary in orientation too.
Lengths are metres, snapped to a 5 cm grid.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from clipnav.sim.apartment.plan import (
    JAMB,
    WALL_THICKNESS,
    DoorPlan,
    FloorPlan,
    Rect,
    RoomPlan,
    Symmetry,
    cut_corner,
    rect_polygon,
)
from clipnav.sim.apartment.windows import windows_for

GRID = 0.05
"""Metres: every plan coordinate is a multiple of this."""
STUB = 0.12
"""Metres of wall between a room corner and the nearest door jamb."""


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """Uniform in [lo, hi], snapped to the grid."""
    return round(round(float(rng.uniform(lo, hi)) / GRID) * GRID, 3)


@dataclass(frozen=True)
class Program:
    """Which rooms an apartment has (living room and kitchen always)."""

    bedrooms: int
    bathrooms: int
    ensuite: bool
    office: bool
    dining: bool

    @property
    def private(self) -> int:
        """Rooms of the night zone that need a door of their own (en-suite excluded)."""
        return self.bedrooms + self.bathrooms - int(self.ensuite) + int(self.office)


def choose_program(rng: np.random.Generator) -> Program:
    """1-3 bedrooms, 1-2 bathrooms, optional office and dining room."""
    bedrooms = int(rng.choice([1, 2, 2, 3]))
    bathrooms = int(rng.choice([1, 2, 2])) if bedrooms > 1 else int(rng.choice([1, 1, 2]))
    ensuite = bathrooms == 2 and rng.random() < 0.75
    office = rng.random() < 0.45
    dining = rng.random() < 0.5
    return Program(bedrooms, bathrooms, ensuite, office, dining)


@dataclass
class _Draft:
    """Mutable plan in the canonical frame, with internal room keys."""

    rooms: list[RoomPlan]
    doors: list[DoorPlan]
    width: float
    depth: float
    entrance: DoorPlan | None = None


def _rect_room(key: str, kind: str, r: Rect) -> RoomPlan:
    return RoomPlan(key, kind, (r,), rect_polygon(r))


def _night_rooms(rng: np.random.Generator, prog: Program) -> list[tuple[str, str, float, bool]]:
    """(key, type, width, has_ensuite) for the rooms that open onto the hallway or hub."""
    rooms: list[tuple[str, str, float, bool]] = []
    for i in range(prog.bedrooms):
        master = i == 0 and prog.ensuite
        width = _u(rng, 5.0, 5.6) if master else _u(rng, 3.1, 4.0)
        rooms.append((f"bed{i}", "bedroom", width, master))
    for i in range(prog.bathrooms - int(prog.ensuite)):
        rooms.append((f"bath{i}", "bathroom", _u(rng, 1.9, 2.4), False))
    if prog.office:
        rooms.append(("office", "office", _u(rng, 2.7, 3.2), False))
    order = rng.permutation(len(rooms))
    return [rooms[int(i)] for i in order]


def _door_near_end(
    room: Rect, axis: str, line: float, key: str, other: str, end: int, width: float
) -> DoorPlan:
    """A leafed door on ``room``'s side at ``line``, next to its low (-1) or high (+1) end."""
    lo, hi = (room.x0, room.x1) if axis == "x" else (room.y0, room.y1)
    offset = WALL_THICKNESS / 2 + STUB + JAMB
    if end < 0:
        hinge_t, centre = lo + offset, lo + offset + width / 2
    else:
        hinge_t, centre = hi - offset, hi - offset - width / 2
    hinge = (hinge_t, line) if axis == "x" else (line, hinge_t)
    return DoorPlan(other, key, axis, line, centre, width, leaf_room=key, hinge=hinge)


def _ensuite(
    rng: np.random.Generator, bed: Rect, key: str, outer_north: bool, west: bool, draft: _Draft
) -> tuple[RoomPlan, int]:
    """Cut an en-suite from ``bed``'s outer corner; return the L-shaped bedroom and the
    end (-1 west, +1 east) where the bedroom's own door must go."""
    bw, bd = _u(rng, 2.1, 2.4), _u(rng, 2.2, 2.5)
    corner = ("n" if outer_north else "s") + ("w" if west else "e")
    rects, cut, poly = cut_corner(bed, corner, bw, bd)
    bath_key = f"{key}_bath"
    draft.rooms.append(RoomPlan(bath_key, "bathroom", (cut,), rect_polygon(cut), parent=key))
    line = cut.y0 if outer_north else cut.y1
    width = _u(rng, 0.9, 0.95)
    door = _door_near_end(cut, "x", line, key, bath_key, -1 if west else 1, width)
    draft.doors.append(door)
    return RoomPlan(key, "bedroom", rects, poly), (1 if west else -1)


def _strip(
    rng: np.random.Generator,
    rooms: list[tuple[str, str, float, bool]],
    x0: float,
    y0: float,
    y1: float,
    door_line: float,
    hub: str,
    draft: _Draft,
    hub_range: tuple[float, float] | None = None,
) -> None:
    """Lay ``rooms`` side by side from ``x0`` in the strip [y0, y1]; each gets a door on
    ``door_line`` (y0 or y1) into room ``hub``."""
    x = x0
    outer_north = door_line == y0
    for key, kind, width, master in rooms:
        r = Rect(x, y0, x + width, y1)
        end = int(rng.choice([-1, 1]))
        if master:
            room, end = _ensuite(rng, r, key, outer_north, bool(rng.random() < 0.5), draft)
        else:
            room = _rect_room(key, kind, r)
        if hub_range is not None and not master:
            if r.x0 < hub_range[0] - 1e-6:
                end = 1
            elif r.x1 > hub_range[1] + 1e-6:
                end = -1
        draft.rooms.append(room)
        draft.doors.append(_door_near_end(r, "x", door_line, key, hub, end, _u(rng, 0.9, 1.0)))
        x += width


def _balance(
    rooms: list[tuple[str, str, float, bool]], total: float
) -> list[tuple[str, str, float, bool]]:
    """Stretch the widths of a strip to ``total`` metres, favouring non-bathrooms."""
    extra = total - sum(r[2] for r in rooms)
    if extra <= 1e-9:
        return rooms
    flexible = [i for i, r in enumerate(rooms) if r[1] != "bathroom"] or list(range(len(rooms)))
    share = round(extra / len(flexible) / GRID) * GRID
    out = list(rooms)
    for i in flexible:
        out[i] = (out[i][0], out[i][1], out[i][2] + share, out[i][3])
    last = flexible[-1]
    out[last] = (
        out[last][0],
        out[last][1],
        out[last][2] + extra - share * len(flexible),
        out[last][3],
    )
    return out


def corridor(rng: np.random.Generator, prog: Program) -> _Draft:
    """Day zone x in [0, xd], hallway along x in the night zone with rooms on both sides."""
    night = _night_rooms(rng, prog)
    top: list[tuple[str, str, float, bool]] = []
    bottom: list[tuple[str, str, float, bool]] = []
    for room in sorted(night, key=lambda r: -r[2]):
        (top if sum(r[2] for r in top) <= sum(r[2] for r in bottom) else bottom).append(room)
    wc = _u(rng, 1.25, 1.45)

    def min_depth(rooms: list[tuple[str, str, float, bool]]) -> float:
        return 3.7 if any(r[3] for r in rooms) else 3.2  # a master bedroom with en-suite

    dt, db = _u(rng, min_depth(top), 4.3), _u(rng, min_depth(bottom), 4.2)
    night_w = max(sum(r[2] for r in top), sum(r[2] for r in bottom))
    top, bottom = _balance(top, night_w), _balance(bottom, night_w)
    xd = _u(rng, 5.8, 6.6) if prog.dining else _u(rng, 4.4, 5.6)
    depth = db + wc + dt
    width = xd + night_w
    dk = _u(rng, 2.8, min(3.5, dt - 0.3))
    draft = _Draft([], [], width, depth)
    yk = depth - dk
    hall = Rect(xd, db, width, db + wc)
    draft.rooms.append(_rect_room("living", "living room", Rect(0, 0, xd, yk)))
    draft.rooms.append(_rect_room("hall", "hallway", hall))
    xk = _u(rng, 2.8, xd - 3.0) if prog.dining else xd
    draft.rooms.append(_rect_room("kitchen", "kitchen", Rect(0, yk, xk, depth)))
    draft.doors.append(DoorPlan("living", "kitchen", "x", yk, _u(rng, 0.9, xk - 0.9), 1.0))
    if prog.dining:
        draft.rooms.append(_rect_room("dining", "dining room", Rect(xk, yk, xd, depth)))
        draft.doors.append(DoorPlan("living", "dining", "x", yk, _u(rng, xk + 0.9, xd - 0.9), 1.1))
        draft.doors.append(
            DoorPlan("kitchen", "dining", "y", xk, _u(rng, yk + 0.8, depth - 0.8), 0.95)
        )
    clear = min(1.0, wc - WALL_THICKNESS - 2 * JAMB - 0.04)
    draft.doors.append(DoorPlan("living", "hall", "y", xd, db + wc / 2, round(clear, 3)))
    _strip(rng, top, xd, db + wc, depth, db + wc, "hall", draft)
    _strip(rng, bottom, xd, 0.0, db, db, "hall", draft)
    draft.entrance = DoorPlan("hall", None, "y", width, db + wc / 2, 0.95)
    return draft


def open_plan(rng: np.random.Generator, prog: Program) -> _Draft:
    """Bottom strip: (dining,) living room (, end room); top strip: kitchen + private rooms."""
    night = _night_rooms(rng, prog)
    end_room = None
    if len(night) >= 3:
        candidates = [r for r in night if r[1] in ("office", "bathroom")]
        if candidates:
            end_room = candidates[0]
            night.remove(end_room)
    wk = _u(rng, 2.9, 3.6)
    dtop = _u(rng, 3.7 if prog.ensuite else 3.3, 4.3)
    dl = _u(rng, 3.9, 4.8)
    width = wk + sum(r[2] for r in night)
    draft = _Draft([], [], width, dl + dtop)
    xl0 = wk if prog.dining else 0.0
    xl1 = width
    if end_room is not None:
        we = min(_u(rng, 2.5, 3.1), night[-1][2] - 1.6) if night else 0.0
        if we >= 2.3:
            xl1 = width - we
            er = Rect(xl1, 0.0, width, dl)
            draft.rooms.append(_rect_room(end_room[0], end_room[1], er))
            end = int(rng.choice([-1, 1]))
            door = _door_near_end(er, "y", xl1, end_room[0], "living", end, _u(rng, 0.9, 1.0))
            draft.doors.append(door)
        else:
            night.append(end_room)
            width += end_room[2]
            xl1 = width
            draft.width = width
    living = Rect(xl0, 0.0, xl1, dl)
    draft.rooms.append(_rect_room("living", "living room", living))
    draft.rooms.append(_rect_room("kitchen", "kitchen", Rect(0.0, dl, wk, dl + dtop)))
    below = "dining" if prog.dining else "living"
    draft.doors.append(DoorPlan(below, "kitchen", "x", dl, _u(rng, 0.9, wk - 0.9), 1.0))
    if prog.dining:
        draft.rooms.append(_rect_room("dining", "dining room", Rect(0.0, 0.0, wk, dl)))
        draft.doors.append(DoorPlan("dining", "living", "y", wk, _u(rng, 0.9, dl - 0.9), 1.1))
    _strip(rng, night, wk, dl, dl + dtop, dl, "living", draft, hub_range=(xl0, xl1))
    ex = _u(rng, xl0 + 0.8, xl1 - 0.8)
    draft.entrance = DoorPlan("living", None, "x", 0.0, ex, 0.95)
    return draft


def finish(draft: _Draft, rng: np.random.Generator) -> FloorPlan:
    """Add windows, apply a random symmetry and rename rooms, doors and windows to ids."""
    windows = windows_for(
        draft.rooms, Rect(0.0, 0.0, draft.width, draft.depth), draft.entrance, rng
    )
    sym = Symmetry(
        bool(rng.random() < 0.5),
        bool(rng.random() < 0.5),
        bool(rng.random() < 0.5),
        draft.width,
        draft.depth,
    )
    rooms = [sym.room(r) for r in draft.rooms]
    doors = [sym.door(d) for d in draft.doors]
    wins = [sym.window(w) for w in windows]
    entrance = sym.door(draft.entrance) if draft.entrance else None
    order = sorted(rooms, key=lambda r: (round(r.centroid[0], 3), round(r.centroid[1], 3)))
    ids = {r.key: f"room_{i}" for i, r in enumerate(order)}

    def rename(key: str | None) -> str | None:
        return None if key is None else ids[key]

    rooms_out = tuple(replace(r, key=ids[r.key], parent=rename(r.parent)) for r in order)
    doors_out = [
        replace(d, a=ids[d.a], b=rename(d.b), leaf_room=rename(d.leaf_room)) for d in doors
    ]
    doors_out.sort(key=lambda d: (round(d.xy[0], 3), round(d.xy[1], 3)))
    if entrance is not None:
        doors_out.append(replace(entrance, a=ids[entrance.a]))
    wins_out = sorted(
        (replace(w, room=ids[w.room]) for w in wins),
        key=lambda w: (round(w.xy[0], 3), round(w.xy[1], 3)),
    )
    return FloorPlan(tuple(rooms_out), tuple(doors_out), tuple(wins_out), sym.footprint())


def _shared_span(draft: _Draft, door: DoorPlan) -> tuple[float, float] | None:
    """The interval along ``door``'s wall line shared by both its rooms (outer wall: a's side)."""

    def spans(key: str | None) -> list[tuple[float, float]]:
        if key is None:
            return [(-1e9, 1e9)]
        out = []
        room = next(r for r in draft.rooms if r.key == key)
        for r in room.rects:
            if door.axis == "x" and (abs(r.y0 - door.line) < 1e-6 or abs(r.y1 - door.line) < 1e-6):
                out.append((r.x0, r.x1))
            if door.axis == "y" and (abs(r.x0 - door.line) < 1e-6 or abs(r.x1 - door.line) < 1e-6):
                out.append((r.y0, r.y1))
        return out

    for a0, a1 in spans(door.a):
        for b0, b1 in spans(door.b):
            lo, hi = max(a0, b0), min(a1, b1)
            if lo - 1e-6 <= door.centre <= hi + 1e-6:
                return lo, hi
    return None


def _valid(draft: _Draft) -> bool:
    """Every door lies inside the wall its two rooms share, with a wall stub either side."""
    for door in [*draft.doors, *([draft.entrance] if draft.entrance else [])]:
        span = _shared_span(draft, door)
        if span is None:
            return False
        half = door.width / 2 + JAMB
        margin = WALL_THICKNESS / 2 + 0.05
        if door.centre - half < span[0] + margin or door.centre + half > span[1] - margin:
            return False
    return True


def make_plan(rng: np.random.Generator, max_tries: int = 60) -> FloorPlan:
    """A random apartment of 60-120 m2 and 5-8 rooms."""
    for _ in range(max_tries):
        prog = choose_program(rng)
        use_corridor = prog.private >= 3 and rng.random() < 0.65
        hall = 1 if use_corridor else 0
        count = 2 + prog.bedrooms + prog.bathrooms + int(prog.office) + int(prog.dining) + hall
        if not 5 <= count <= 8:
            continue
        draft = corridor(rng, prog) if use_corridor else open_plan(rng, prog)
        area = draft.width * draft.depth
        living = next(r for r in draft.rooms if r.type == "living room").area
        aspect = max(draft.width, draft.depth) / min(draft.width, draft.depth)
        if 60.0 <= area <= 120.0 and living <= 42.0 and aspect < 2.2 and _valid(draft):
            return finish(draft, rng)
    raise RuntimeError("no floor plan met the size limits; this is a bug in the templates")
