"""What goes in each room type and where: living rooms, bedrooms, dining rooms, offices,
halls. Kitchens and bathrooms are in :mod:`sim.apartment.wet_rooms`.

Each ``furnish_*`` function places the objects a person expects (the required categories
of :data:`REQUIRED`) and some optional ones, through a :class:`Placer`. It raises
:class:`LayoutError` when a required object does not fit; the generator then tries another
floor plan. Lengths are metres, yaw radians.
"""

from __future__ import annotations

import math
from typing import TypeVar

from clipnav.sim.apartment import bedroom as bd
from clipnav.sim.apartment import furniture as fu
from clipnav.sim.apartment.layout import Placed, Placer, Slot
from clipnav.sim.apartment.parts import Kit, Model
from clipnav.sim.apartment.plan import WALL_HEIGHT
from clipnav.sim.errors import ClipNavError

T = TypeVar("T")

REQUIRED: dict[str, tuple[str, ...]] = {
    "kitchen": ("counter", "cabinet", "fridge", "stove", "sink"),
    "bathroom": ("toilet", "sink", "mirror", "towel rack"),
    "bedroom": ("bed", "pillow", "blanket", "nightstand", "wardrobe", "lamp"),
    "living room": ("sofa", "coffee table", "tv", "tv stand", "rug", "plant", "bookshelf"),
    "dining room": ("dining table", "chair", "lamp"),
    "office": ("desk", "office chair", "shelf"),
    "hallway": (),
}
"""Object categories every room of a type has (a bathroom also has a bathtub or a shower)."""


class LayoutError(ClipNavError):
    """A required object did not fit (internal: the generator retries with a new plan)."""


def local_to_world(x: float, y: float, yaw: float, lx: float, ly: float) -> tuple[float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * lx - s * ly, y + s * lx + c * ly)


def need(value: T | None | bool, what: str) -> T:
    """``value`` when it is truthy, else :class:`LayoutError` naming ``what``."""
    if not value:
        raise LayoutError(f"could not place {what}")
    return value  # type: ignore[return-value]


def by_corner(slots: list[Slot], pl: Placer) -> list[Slot]:
    """Slots sorted by distance to the nearest end of their wall (corners first)."""

    def key(s: Slot) -> float:
        _, _, lo, hi = pl.side_info(s.side)
        w = s.rect.w if s.side in ("S", "N") else s.rect.h
        return min(s.t - w / 2 - lo, hi - s.t - w / 2)

    return sorted(slots, key=key)


def try_in_order(pl: Placer, model: Model, slots: list[Slot], limit: int = 60) -> Slot | None:
    for s in slots[:limit]:
        if pl.place_slot(model, s):
            return s
    return None


def wall_item(pl: Placer, model: Model, side: str, t: float, w: float, depth: float) -> None:
    """Hang ``model`` on wall ``side`` centred at ``t`` (its back at the wall face)."""
    s = pl.slot(side, t, w, depth, 0.0, gap=0.0)
    pl.add(model, s.x, s.y, s.yaw, s.rect)


def picture(pl: Placer, k: Kit, side: str, t: float, z0: float = 1.45) -> None:
    """A framed picture on wall ``side`` at ``t`` (decoration: group 3, no collision),
    unless a window or a door is in the way."""
    w, h = k.u(0.5, 0.9), k.u(0.4, 0.6)
    if any(a < t + w / 2 and t - w / 2 < b for a, b in pl.window_parts(side) + pl.door_parts(side)):
        return
    frame = (
        k.p.wood(k.pick(k.style.woods))
        if k.style.classic
        else k.p.plain(k.pick(("black", "white", "oak")))
    )
    m = Model("picture")
    k.span(m, "frame", (-w / 2, -0.015, z0), (w / 2, 0.01, z0 + h), frame, collide=False)
    art = k.p.special(f"art{int(k.rng.integers(0, 3))}")
    k.span(
        m,
        "art",
        (-w / 2 + 0.04, 0.01, z0 + 0.04),
        (w / 2 - 0.04, 0.015, z0 + h - 0.04),
        art,
        collide=False,
    )
    s = pl.slot(side, t, w, 0.03, 0.0, gap=0.0)
    pl.decor.append((m, s.x, s.y, s.yaw))


def furnish_living(pl: Placer, k: Kit) -> None:
    sofa_w = k.u(1.8, 2.3)
    stand_w = min(k.u(1.2, 1.6), sofa_w - 0.1)
    sides = ["S", "N", "W", "E"]
    k.rng.shuffle(sides)
    opposite = {"S": "N", "N": "S", "W": "E", "E": "W"}
    sofa, stand = fu.sofa(k, sofa_w), fu.tv_stand(k, stand_w)
    chosen: Slot | None = None
    for side in sides:
        if (pl.inner.h if side in ("S", "N") else pl.inner.w) < 3.3:
            continue
        candidates = pl.slots(sofa_w, 0.9, 1.0, False, (side,))
        candidates.sort(key=lambda c: abs(c.t - _mid(pl, side)) + 0.4 * float(k.rng.random()))
        for s in candidates[:12]:
            snap = pl.snapshot()
            if not pl.place_slot(sofa, s):
                continue
            facing = [
                o
                for o in pl.slots(stand_w, 0.42, 0.8, False, (opposite[side],))
                if abs(o.t - s.t) <= 0.6
            ]
            facing.sort(key=lambda o: abs(o.t - s.t))
            if try_in_order(pl, stand, facing, 6) is not None:
                chosen = s
                break
            pl.restore(snap)
        if chosen is not None:
            break
    s = need(chosen, "sofa and tv")
    st = pl.placed[-1]
    pl.add(fu.tv(k, min(1.3, stand_w - 0.15), 0.5), st.x, st.y, st.yaw, st.reach)
    # Coffee table in front of the sofa, and a rug under it.
    tw, td = k.u(1.0, 1.2), k.u(0.55, 0.65)
    tx, ty = local_to_world(s.x, s.y, s.yaw, 0.0, 0.45 + 0.4 + td / 2)
    need(pl.place(fu.coffee_table(k, tw, td), tx, ty, s.yaw, allow_reserved=True), "coffee table")
    rx, ry = local_to_world(s.x, s.y, s.yaw, 0.0, 0.45 + 0.35 + td / 2)
    rug_w, rug_d = min(sofa_w + 0.2, 2.4), td + 0.9
    pl.add(fu.rug(k, rug_w, rug_d), rx, ry, s.yaw, pl.placed[-1].reach)
    used = {s.side, opposite[s.side]}
    rest = [x for x in ("S", "N", "W", "E") if x not in used] + sorted(used)
    shelf_w = k.u(0.8, 1.0)
    shelf = fu.shelf_unit(k, "bookshelf", shelf_w, 0.34, k.u(1.8, 2.0))
    shelf_slots = [
        x for side in rest for x in _shuffled(k, pl.slots(shelf_w, 0.34, 0.7, True, (side,)))
    ]
    need(try_in_order(pl, shelf, shelf_slots, 80), "bookshelf")
    need(
        try_in_order(
            pl, fu.plant(k, k.u(0.9, 1.4)), by_corner(pl.slots(0.42, 0.42, 0.4, False), pl)
        ),
        "plant",
    )
    if k.rng.random() < 0.6:
        for sx in (-1, 1):
            ex, ey = local_to_world(s.x, s.y, s.yaw, sx * (sofa_w / 2 + 0.25), -0.2)
            if pl.place(bd.floor_lamp(k), ex, ey, s.yaw):
                break
    picture(pl, k, s.side, s.t, 1.25)


def _shuffled(k: Kit, slots: list[Slot]) -> list[Slot]:
    return [slots[int(i)] for i in k.rng.permutation(len(slots))]


def _mid(pl: Placer, side: str) -> float:
    _, _, lo, hi = pl.side_info(side)
    return (lo + hi) / 2


def furnish_bedroom(pl: Placer, k: Kit) -> None:
    small = min(pl.inner.w, pl.inner.h) < 2.9
    bw = k.u(0.9, 1.0) if small else k.u(1.4, 1.6)
    length = k.u(2.0, 2.1)
    wood = k.pick(k.style.woods)
    bed = bd.bed(k, bw, length)
    ns = 0.45 + 0.03
    # (slot, along-wall offset of the bed in the slot): room for two nightstands, else one.
    options = [(s, 0.0) for s in pl.slots(bw + 2 * ns, length, 0.7, True)]
    options += [(s, sx * ns / 2) for s in pl.slots(bw + ns, length, 0.7, True) for sx in (-1, 1)]
    options += [(s, sx * ns / 2) for s in pl.slots(bw + ns, length, 0.7, False) for sx in (-1, 1)]
    order = sorted(
        range(len(options)),
        key=lambda i: (
            abs(options[i][1]) > 0,
            abs(options[i][0].t - _mid(pl, options[i][0].side)) + 1.5 * float(k.rng.random()),
        ),
    )
    bed_p = None
    mattress_top = (0.32 if k.style.slim_legs else 0.36) + 0.2
    wardrobe_w = k.u(1.0, 1.8)
    for i in order[:40]:
        s, off = options[i]
        snap = pl.snapshot()
        bx, by = local_to_world(s.x, s.y, s.yaw, off, 0.0)
        if not pl.place(bed, bx, by, s.yaw, s.front):
            continue
        b = pl.placed[-1]
        count = 0
        for sx in (-1, 1):
            nx, ny = local_to_world(b.x, b.y, b.yaw, sx * (bw / 2 + ns - 0.225), -length / 2 + 0.21)
            if pl.place(bd.nightstand(k, wood), nx, ny, b.yaw):
                count += 1
                if count == 1 or k.rng.random() < 0.5:
                    pl.add(bd.table_lamp(k, 0.55), nx, ny, b.yaw, pl.placed[-1].reach)
        if count and _wardrobe(pl, k, wardrobe_w):
            bed_p = b
            break
        pl.restore(snap)
    b = need(bed_p, "bed, nightstand and wardrobe")
    colour = k.pick(k.style.fabrics)
    for i in range(1 if bw < 1.2 else 2):
        px = 0.0 if bw < 1.2 else (i - 0.5) * bw / 2
        wx, wy = local_to_world(b.x, b.y, b.yaw, px, -length / 2 + 0.3)
        pl.add(
            bd.pillow(k, k.pick(("white", "cream", colour))).shifted(mattress_top),
            wx,
            wy,
            b.yaw,
            b.reach,
        )
    bl = round(length * 0.62, 2)
    wx, wy = local_to_world(b.x, b.y, b.yaw, 0.0, length / 2 - 0.03 - bl / 2)
    pl.add(bd.blanket(k, bw - 0.06, bl, colour).shifted(mattress_top), wx, wy, b.yaw, b.reach)
    if k.rng.random() < 0.5:
        try_in_order(pl, bd.dresser(k, wood), _shuffled(k, pl.slots(1.0, 0.48, 0.6, False)), 40)
    if k.rng.random() < 0.4:
        try_in_order(
            pl, fu.plant(k, k.u(0.8, 1.2)), by_corner(pl.slots(0.42, 0.42, 0.4, False), pl), 20
        )
    side = next(
        x
        for x, yaw in (("S", 0.0), ("N", math.pi), ("W", -math.pi / 2), ("E", math.pi / 2))
        if abs(math.remainder(yaw - b.yaw, 2 * math.pi)) < 1e-6
    )
    picture(pl, k, side, b.x if side in ("S", "N") else b.y, 1.35)


def _wardrobe(pl: Placer, k: Kit, first_width: float) -> bool:
    for width in dict.fromkeys((first_width, 1.2, 0.9)):
        if try_in_order(
            pl, bd.wardrobe(k, width), _shuffled(k, pl.slots(width, 0.6, 0.65, True)), 25
        ):
            return True
    return False


def furnish_dining(pl: Placer, k: Kit) -> None:
    inner = pl.inner
    along_x = inner.w >= inner.h
    length, width = (inner.w, inner.h) if along_x else (inner.h, inner.w)
    tw = min(k.u(1.4, 1.8), length - 1.6)
    td = min(k.u(0.85, 0.95), width - 1.7)
    need(tw >= 0.9 and td >= 0.75, "dining table (room too small)")
    wood = k.pick(k.style.woods)
    seat = k.pick(k.style.fabrics) if k.style.classic else None
    table_m = fu.dining_table(k, tw, td, wood)
    chair_m = fu.chair(k, wood, seat)
    per_side = 2 if tw >= 1.4 else 1
    seats = []  # (local x, local y, yaw offset) around the table, in table axes
    for side in (-1, 1):
        for i in range(per_side):
            lx = 0.0 if per_side == 1 else (i - 0.5) * tw / 2
            seats.append((lx, side * (td / 2 + 0.26), 0.0 if side < 0 else math.pi))
    ends = [(side * (tw / 2 + 0.27), 0.0, -side * math.pi / 2) for side in (-1, 1)]
    configs = [
        seats + ends,
        seats,
        seats[:per_side] + ends,
        seats[:per_side] + seats[per_side:][:1],
        seats[:per_side],
        ends,
    ]
    cx0, cy0 = inner.centre
    offsets = sorted(
        ((dx * 0.1, dy * 0.1) for dx in range(-8, 9) for dy in range(-8, 9)),
        key=lambda o: math.hypot(*o),
    )
    placed = None
    for dx, dy in offsets[:60]:
        for yaw in (0.0, math.pi / 2) if along_x else (math.pi / 2, 0.0):
            snap = pl.snapshot()
            if not pl.place(table_m, cx0 + dx, cy0 + dy, yaw):
                continue
            for config in configs:
                inner_snap = pl.snapshot()
                chairs = 0
                for lx, ly, dyaw in config:
                    x, y = local_to_world(cx0 + dx, cy0 + dy, yaw, lx, ly)
                    chairs += pl.place(chair_m, x, y, yaw + dyaw)
                if chairs == len(config) and chairs >= 2:
                    placed = (cx0 + dx, cy0 + dy, yaw)
                    break
                pl.restore(inner_snap)
            if placed:
                break
            pl.restore(snap)
        if placed:
            break
    cx, cy, yaw = need(placed, "dining table and chairs")
    table = next(p for p in pl.placed if p.model is table_m)
    pl.add(bd.pendant_lamp(k, WALL_HEIGHT), cx, cy, yaw, table.reach)
    if k.rng.random() < 0.6:
        cab = fu.console(k, k.u(1.0, 1.4), 0.42)
        try_in_order(pl, cab, _shuffled(k, pl.slots(cab.footprint[0], 0.42, 0.6, False)), 40)
    if k.rng.random() < 0.6:
        try_in_order(
            pl, fu.plant(k, k.u(0.9, 1.3)), by_corner(pl.slots(0.42, 0.42, 0.4, False), pl), 20
        )


def furnish_office(pl: Placer, k: Kit) -> None:
    dw, dd = k.u(1.2, 1.4), k.u(0.6, 0.7)
    desk = fu.desk(k, dw, dd)
    chair = fu.office_chair(k)
    placed = None
    for s in _shuffled(k, pl.slots(dw, dd, 1.0, False))[:60]:
        snap = pl.snapshot()
        if not pl.place_slot(desk, s):
            continue
        placed = pl.placed[-1]
        cx, cy = local_to_world(s.x, s.y, s.yaw, -0.15, dd / 2 + 0.32)
        if pl.place(chair, cx, cy, s.yaw + math.pi, allow_reserved=True):
            break
        pl.restore(snap)
        placed = None
    d: Placed = need(placed, "desk and office chair")
    lx, ly = local_to_world(d.x, d.y, d.yaw, dw / 2 - 0.18, -dd / 2 + 0.15)
    pl.add(bd.table_lamp(k, 0.75, 0.4), lx, ly, d.yaw, d.reach)
    shelf_w = k.u(0.8, 1.0)
    shelf = fu.shelf_unit(k, "shelf", shelf_w, 0.35, k.u(1.2, 1.8), books=0.6)
    need(try_in_order(pl, shelf, _shuffled(k, pl.slots(shelf_w, 0.35, 0.7, True)), 80), "shelf")
    if k.rng.random() < 0.5:
        try_in_order(
            pl, fu.plant(k, k.u(0.8, 1.2)), by_corner(pl.slots(0.42, 0.42, 0.4, False), pl), 20
        )


def furnish_hallway(pl: Placer, k: Kit) -> None:
    if k.rng.random() < 0.7:
        cab = fu.console(k, k.u(0.8, 1.1), 0.33)
        try_in_order(pl, cab, _shuffled(k, pl.slots(cab.footprint[0], 0.33, 0.5, False)), 30)
    if k.rng.random() < 0.5:
        try_in_order(
            pl, fu.plant(k, k.u(0.8, 1.1)), by_corner(pl.slots(0.42, 0.42, 0.3, False), pl), 20
        )
