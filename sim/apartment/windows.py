"""Window placement on the outer walls of a floor plan (metres; sill/top above floor)."""

from __future__ import annotations

import numpy as np
from clipnav.sim.apartment.plan import DoorPlan, Rect, RoomPlan, WindowPlan

GRID = 0.05


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """Uniform in [lo, hi], snapped to the 5 cm grid."""
    return round(round(float(rng.uniform(lo, hi)) / GRID) * GRID, 3)


def windows_for(
    rooms: list[RoomPlan], fp: Rect, entrance: DoorPlan | None, rng: np.random.Generator
) -> list[WindowPlan]:
    """Windows on every outer wall (on the footprint ``fp``) long enough, by room type:
    none in hallways, a small high one in bathrooms, higher sills in kitchens."""
    out: list[WindowPlan] = []
    for room in rooms:
        if room.type == "hallway":
            continue
        for r in room.rects:
            sides = (
                ("x", r.y0, r.x0, r.x1, fp.y0),
                ("x", r.y1, r.x0, r.x1, fp.y1),
                ("y", r.x0, r.y0, r.y1, fp.x0),
                ("y", r.x1, r.y0, r.y1, fp.x1),
            )
            for axis, line, lo, hi, outer in sides:
                if abs(line - outer) > 1e-6:
                    continue
                lo, hi = _avoid_entrance(entrance, axis, line, lo, hi)
                out.extend(_place_windows(rng, room, axis, line, lo, hi))
    return out


def _avoid_entrance(
    ent: DoorPlan | None, axis: str, line: float, lo: float, hi: float
) -> tuple[float, float]:
    if ent is None or ent.axis != axis or abs(ent.line - line) > 1e-6 or not lo < ent.centre < hi:
        return lo, hi
    # Keep the longer side of the wall next to the front door (1.3 m kept clear around it).
    left, right = (lo, ent.centre - 1.3), (ent.centre + 1.3, hi)
    return left if left[1] - left[0] >= right[1] - right[0] else right


def _place_windows(
    rng: np.random.Generator, room: RoomPlan, axis: str, line: float, lo: float, hi: float
) -> list[WindowPlan]:
    span = hi - lo - 2 * 0.45
    kind = room.type
    if kind == "bathroom":
        if span < 0.7:
            return []
        return [WindowPlan(room.key, axis, line, (lo + hi) / 2, 0.7, 1.45, 2.05)]
    if span < 1.0:
        return []
    count = 1 if span < 3.4 or kind not in ("living room", "dining room") else 2
    width = (
        min(_u(rng, 1.1, 1.6), span / count - 0.3) if count > 1 else min(_u(rng, 1.0, 1.6), span)
    )
    sill = 1.0 if kind == "kitchen" else 0.85
    step = (hi - lo) / count
    return [
        WindowPlan(room.key, axis, line, lo + step * (i + 0.5), round(width, 3), sill, 2.15)
        for i in range(count)
    ]
