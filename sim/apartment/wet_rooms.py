"""Kitchens (a counter run of fridge, sink counter, stove and counter, with wall cabinets)
and bathrooms (bathtub or shower, toilet, vanity sink with mirror, towel rack).

Lengths are metres; ``t`` is the along-wall coordinate of a side of the room's main rect.
"""

from __future__ import annotations

from clipnav.sim.apartment import fixtures as fx
from clipnav.sim.apartment.layout import Placer, Slot, place_all
from clipnav.sim.apartment.parts import Kit
from clipnav.sim.apartment.plan import Rect
from clipnav.sim.apartment.rooms import _shuffled, by_corner, need, try_in_order, wall_item


def _overlaps(a: float, b: float, spans: list[tuple[float, float]]) -> bool:
    return any(lo < b and a < hi for lo, hi in spans)


def _kitchen_run(
    pl: Placer,
    k: Kit,
    side: str,
    lo: float,
    run: float,
    front: str,
    top: str,
    with_fridge: bool = True,
) -> bool:
    """Fridge, sink counter, stove and counter along ``side`` from ``lo``; True when placed.
    Without ``with_fridge`` the fridge stands on another wall."""
    windows = pl.window_parts(side)
    rest = run - 0.6 - (0.7 if with_fridge else 0.0)
    c1 = max(0.8, round(rest * float(k.rng.uniform(0.5, 0.7)), 2))
    c2 = round(rest - c1, 2)
    if c2 < 0.4:
        c1, c2 = round(rest, 2), 0.0
    pieces = [("fridge", 0.7)] if with_fridge else []
    pieces += [("counter", c1), ("stove", 0.6)] + ([("counter", c2)] if c2 else [])
    if with_fridge and _overlaps(lo, lo + 0.7, windows):
        pieces.reverse()
        if _overlaps(lo + run - 0.7, lo + run, windows):
            return False
    t = lo
    counters: list[tuple[Slot, float]] = []
    for kind, w in pieces:
        if kind == "fridge":
            model, d = fx.fridge(k), 0.68
        elif kind == "stove":
            model, d = fx.stove(k), 0.62
        else:
            model, d = fx.counter(k, w, front, top), 0.62
            if not _overlaps(t, t + w, windows):
                fx.backsplash(k, model, w, d)
        s = pl.slot(side, t + w / 2, w, d, 1.0)
        if not pl.place_slot(model, s):
            return False
        if kind == "counter":
            counters.append((s, w))
        t += w
    sink_slot, sink_w = counters[0]
    pl.add(
        fx.kitchen_sink(k, min(0.75, sink_w - 0.1)),
        sink_slot.x,
        sink_slot.y,
        sink_slot.yaw,
        sink_slot.rect,
    )
    fridge_slots = [] if with_fridge else _shuffled(k, pl.slots(0.7, 0.68, 0.9, True))
    if not with_fridge and not try_in_order(pl, fx.fridge(k), fridge_slots, 40):
        return False
    cabinets = 0
    for s, w in counters:
        if not _overlaps(s.t - w / 2, s.t + w / 2, windows):
            wall_item(pl, fx.wall_cabinet(k, w, front), side, s.t, w, 0.34)
            cabinets += 1
    if not cabinets:
        fridge = next(p for p in pl.placed if p.model.category == "fridge")
        t_f = fridge.x if side in ("S", "N") else fridge.y
        wall_item(pl, fx.wall_cabinet(k, 0.7, front, z0=1.92, h=0.45), side, t_f, 0.7, 0.34)
    return True


def furnish_kitchen(pl: Placer, k: Kit) -> None:
    s = k.style
    front = (
        k.p.plain(k.pick(("white", "lightgrey", "sage", "navy")))
        if not s.classic
        else k.p.wood(k.pick(s.woods))
    )
    top = k.p.finish("stone", s.counter_top, 0.3)
    sides = ["S", "N", "W", "E"]
    k.rng.shuffle(sides)
    for side in sorted(sides, key=lambda x: -pl.wall_length(x)):
        length = pl.wall_length(side)
        run = min(3.6, round(length - 0.1, 2))
        while run >= 2.5:
            for slot in _shuffled(k, pl.slots(run, 0.68, 1.0, False, (side,)))[:8]:
                snap = pl.snapshot()
                if _kitchen_run(pl, k, side, slot.t - run / 2, run, front, top):
                    _extras(pl, k)
                    return
                pl.restore(snap)
            run = round(run - 0.3, 2)
    for side in sides:
        for run in (2.4, 2.1, 1.9):
            for slot in _shuffled(k, pl.slots(run, 0.62, 1.0, False, (side,)))[:6]:
                snap = pl.snapshot()
                if _kitchen_run(pl, k, side, slot.t - run / 2, run, front, top, with_fridge=False):
                    _extras(pl, k)
                    return
                pl.restore(snap)
    need(False, "kitchen counter run")


def _extras(pl: Placer, k: Kit) -> None:
    if k.rng.random() < 0.5:
        from clipnav.sim.apartment.furniture import plant

        try_in_order(
            pl, plant(k, k.u(0.8, 1.1)), by_corner(pl.slots(0.42, 0.42, 0.4, False), pl), 20
        )


def furnish_bathroom(pl: Placer, k: Kit) -> None:
    toilet, vanity_m = fx.toilet(k), fx.vanity(k)
    toilets = _shuffled(k, pl.slots(0.4, 0.68, 0.5, False))[:12]
    vanities = (
        _shuffled(k, pl.slots(0.65, 0.46, 0.5, True))[:10]
        + _shuffled(k, pl.slots(0.65, 0.46, 0.5, False))[:6]
    )
    wets: list[tuple] = []
    for length in (1.7, 1.6, 1.5):
        slots = pl.slots(length, 0.75, 0.5, False)
        slots.sort(key=lambda s: pl.wall_length(s.side) - length + 0.3 * float(k.rng.random()))
        wets.append((fx.bathtub(k, length), slots[:6]))
    wets.append((fx.shower(k), by_corner(pl.slots(0.9, 0.9, 0.5, True), pl)[:8]))
    if k.rng.random() < 0.4:
        wets.insert(0, wets.pop())
    chosen = None
    for wet, slots in wets:
        chosen = place_all(pl, [(wet, slots), (toilet, toilets), (vanity_m, vanities)], budget=250)
        if chosen:
            break
    v = need(chosen, "bathtub or shower, toilet and sink")[2]
    mw = k.u(0.5, 0.6)
    busy = [
        p.footprint for p in pl.placed if p.model.category in ("shower", "toilet") and p.footprint
    ]
    if not _overlaps(v.t - mw / 2, v.t + mw / 2, pl.window_parts(v.side)):
        spot: Slot | None = pl.slot(v.side, v.t, mw, 0.03, 0.0, gap=0.0)
    else:
        spot = next(
            (s for s in _shuffled(k, pl.slots(mw, 0.06, 0.0, True)) if _clear_wall(s.rect, busy)),
            None,
        )
    at: Slot = need(spot, "mirror")
    wall_item(pl, fx.mirror(k, mw, 0.7, 1.12), at.side, at.t, mw, 0.03)
    busy += [p.footprint for p in pl.placed if p.model.category == "sink" and p.footprint]
    busy.append(pl.placed[-1].reach)
    towel = k.pick(
        ("white", "paleblue", "sage", "beige")
        if not k.style.classic
        else ("burgundy", "cream", "green", "mustard")
    )
    for s in _shuffled(k, pl.slots(0.6, 0.12, 0.0, False)):
        if (
            not _clear_wall(s.rect, busy)
            or not pl.free(s.rect, allow_reserved=True)
            and not _over_tub(pl, s.rect)
        ):
            continue
        wall_item(pl, fx.towel_rack(k, towel), s.side, s.t, 0.6, 0.1)
        return
    need(False, "towel rack")


def _clear_wall(r: Rect, busy: list[Rect]) -> bool:
    """No busy footprint within 5 cm of the wall stretch ``r``."""
    band = Rect(r.x0 - 0.05, r.y0 - 0.05, r.x1 + 0.05, r.y1 + 0.05)
    return not any(band.overlap(b) > 0 for b in busy)


def _over_tub(pl: Placer, r: Rect) -> bool:
    """True when ``r`` lies over the bathtub only (a towel can hang above its rim)."""
    tubs = [p.footprint for p in pl.placed if p.model.category == "bathtub" and p.footprint]
    return any(t.overlap(r) > 0 for t in tubs) and all(
        p.footprint is None or p.model.category == "bathtub" or p.footprint.overlap(r) == 0
        for p in pl.placed
    )
