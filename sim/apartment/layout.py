"""Furniture placement in one room on a 5 cm occupancy grid, keeping the room walkable.

The grid covers the room's floor inside the wall faces. Door approach zones (and the open
door leaf) are reserved; every placed object reserves a clear zone in front of it. After
each placement the robot's free space (cells farther than ``CLEARANCE`` from furniture and
walls) must still connect every door of the room and come within ``APPROACH`` of every
object; otherwise the placement is undone. Lengths are metres, yaw radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.apartment.parts import Model
from clipnav.sim.apartment.plan import WALL_THICKNESS, FloorPlan, Rect, RoomPlan
from scipy.ndimage import distance_transform_edt, label

RES = 0.05
"""Grid cell size, metres."""
CLEARANCE = 0.35
"""Metres from any obstacle a cell must be to count as free for the robot (radius 0.2 plus
margin), so every path kept open between furniture is at least ~0.7 m wide."""
APPROACH = 0.8
"""Metres: every object needs a reachable free cell this close to its footprint."""
HALF = WALL_THICKNESS / 2
SIDE_YAW = {"S": 0.0, "N": math.pi, "W": -math.pi / 2, "E": math.pi / 2}
"""Yaw that makes an object's front (+y) face into the room from each wall side."""


@dataclass(frozen=True)
class Placed:
    """A model at a pose; ``footprint`` is its world floor rectangle (None: on/above others)."""

    model: Model
    x: float
    y: float
    yaw: float
    footprint: Rect | None
    reach: Rect


@dataclass(frozen=True)
class Slot:
    """A pose with the back against wall ``side``; ``t`` is the along-wall centre."""

    side: str
    t: float
    x: float
    y: float
    yaw: float
    rect: Rect
    front: Rect


def rotated_footprint(x: float, y: float, yaw: float, w: float, d: float) -> Rect:
    """World rectangle of a w x d footprint turned by a multiple of 90 degrees."""
    quarter = round(yaw / (math.pi / 2)) % 2 == 1
    hw, hd = (d / 2, w / 2) if quarter else (w / 2, d / 2)
    return Rect(x - hw, y - hd, x + hw, y + hd)


class Placer:
    """Occupancy grid and placement rules for one room."""

    def __init__(self, room: RoomPlan, plan: FloorPlan) -> None:
        self.room = room
        self.plan = plan
        self.inner = room.rects[0].inset(HALF)
        self.ox = min(r.x0 for r in room.rects)
        self.oy = min(r.y0 for r in room.rects)
        nx = round((max(r.x1 for r in room.rects) - self.ox) / RES)
        ny = round((max(r.y1 for r in room.rects) - self.oy) / RES)
        inside = np.zeros((nx, ny), dtype=bool)
        for r in room.rects:
            inside[self._span(r.x0, r.x1, self.ox), self._span(r.y0, r.y1, self.oy)] = True
        pad = np.pad(inside, 1)
        eroded = pad.copy()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                eroded &= np.roll(np.roll(pad, dx, 0), dy, 1)
        self.interior = eroded[1:-1, 1:-1]
        self.solid = np.zeros_like(self.interior)
        self.reserved = np.zeros_like(self.interior)
        self.seeds: list[tuple[int, int]] = []
        self.placed: list[Placed] = []
        self.decor: list[tuple[Model, float, float, float]] = []
        """Visual-only decoration of the room (pictures): model and pose."""
        self.windows: list[tuple[str, float, float, float, float]] = []
        self._doors()

    def _span(self, a: float, b: float, origin: float) -> slice:
        """Cells whose centres lie in [a, b] (a rectangle covers the cells it mostly covers)."""
        i0 = max(0, math.floor((a - origin) / RES + 0.5 + 1e-9))
        i1 = math.floor((b - origin) / RES + 0.5 + 1e-9)
        return slice(i0, max(i0, i1))

    def cells(self, r: Rect) -> tuple[slice, slice]:
        return self._span(r.x0, r.x1, self.ox), self._span(r.y0, r.y1, self.oy)

    def _side_of(self, axis: str, line: float, centre: float) -> float:
        for r in self.room.rects:
            low, t0, t1 = (r.y0, r.x0, r.x1) if axis == "x" else (r.x0, r.y0, r.y1)
            if abs(low - line) < 1e-6 and t0 - 1e-6 < centre < t1 + 1e-6:
                return 1.0
        return -1.0

    def _band(
        self, axis: str, line: float, side: float, lo: float, hi: float, d0: float, d1: float
    ) -> Rect:
        """Rectangle [lo, hi] along a wall line, from d0 to d1 metres into the room."""
        a, b = sorted((line + side * d0, line + side * d1))
        return Rect(lo, a, hi, b) if axis == "x" else Rect(a, lo, b, hi)

    def _doors(self) -> None:
        key = self.room.key
        for d in self.plan.doors:
            if key not in (d.a, d.b):
                continue
            side = self._side_of(d.axis, d.line, d.centre)
            half = d.width / 2
            depth = 0.8 if d.b is None else (1.05 if d.leaf_room is not None else 0.9)
            zone = self._band(
                d.axis, d.line, side, d.centre - half - 0.15, d.centre + half + 0.15, 0.0, depth
            )
            self.reserved[self.cells(zone)] = True
            if d.b is None:
                continue
            seed = self._band(d.axis, d.line, side, d.centre - 0.01, d.centre + 0.01, 0.45, 0.47)
            i, j = self.cells(seed)
            self.seeds.append(
                (min(i.start, self.interior.shape[0] - 1), min(j.start, self.interior.shape[1] - 1))
            )
            if d.leaf_room == key and d.hinge is not None:
                ht = d.hinge[0] if d.axis == "x" else d.hinge[1]
                toward = 1.0 if ht > d.centre else -1.0
                lo, hi = sorted((ht - toward * 0.12, ht + toward * 0.16))
                leaf = self._band(d.axis, d.line, side, lo, hi, 0.0, HALF + d.width + 0.12)
                t0, t1 = sorted((ht, ht + toward * 0.04))
                panel = self._band(d.axis, d.line, side, t0, t1, HALF, HALF + d.width)
                self.solid[self.cells(panel)] = True
                self.reserved[self.cells(leaf)] = True
        for w in self.plan.windows:
            if w.room == key:
                self.windows.append(
                    (
                        w.axis,
                        w.line,
                        w.centre - w.width / 2 - 0.1,
                        w.centre + w.width / 2 + 0.1,
                        w.sill,
                    )
                )

    # ----------------------------------------------------------------- slots
    def side_info(self, side: str) -> tuple[str, float, float, float]:
        """(axis, wall centre line, along lo, along hi) of a side of the main interior rect."""
        r, inner = self.room.rects[0], self.inner
        return {
            "S": ("x", r.y0, inner.x0, inner.x1),
            "N": ("x", r.y1, inner.x0, inner.x1),
            "W": ("y", r.x0, inner.y0, inner.y1),
            "E": ("y", r.x1, inner.y0, inner.y1),
        }[side]

    def wall_length(self, side: str) -> float:
        _, _, lo, hi = self.side_info(side)
        return hi - lo

    def _open_parts(self, side: str) -> list[tuple[float, float]]:
        """Along-wall intervals of a main-rect side that open onto the room's other rects."""
        main = self.room.rects[0]
        out = []
        for r in self.room.rects[1:]:
            if (
                side == "S"
                and abs(r.y1 - main.y0) < 1e-6
                or side == "N"
                and abs(r.y0 - main.y1) < 1e-6
            ):
                out.append((max(r.x0, main.x0) - 0.3, min(r.x1, main.x1) + 0.3))
            if (
                side == "W"
                and abs(r.x1 - main.x0) < 1e-6
                or side == "E"
                and abs(r.x0 - main.x1) < 1e-6
            ):
                out.append((max(r.y0, main.y0) - 0.3, min(r.y1, main.y1) + 0.3))
        return out

    def door_parts(self, side: str) -> list[tuple[float, float]]:
        """Along-wall intervals of door openings (with frames) on a side of the main rect."""
        axis, line, lo, hi = self.side_info(side)
        return [
            (d.centre - d.width / 2 - 0.1, d.centre + d.width / 2 + 0.1)
            for d in self.plan.doors
            if self.room.key in (d.a, d.b) and d.axis == axis and abs(d.line - line) < 1e-6
        ]

    def window_parts(self, side: str) -> list[tuple[float, float]]:
        """Along-wall intervals of windows (with 10 cm margins) on a side of the main rect."""
        axis, line, _, _ = self.side_info(side)
        return [(a, b) for ax, ln, a, b, _ in self.windows if ax == axis and abs(ln - line) < 1e-6]

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, int]:
        return self.solid.copy(), self.reserved.copy(), len(self.placed)

    def restore(self, snap: tuple[np.ndarray, np.ndarray, int]) -> None:
        self.solid, self.reserved = snap[0].copy(), snap[1].copy()
        del self.placed[snap[2] :]

    def slot(
        self, side: str, t: float, w: float, d: float, front: float, gap: float = 0.01
    ) -> Slot:
        inner = self.inner
        yaw = SIDE_YAW[side]
        if side == "S":
            x, y = t, inner.y0 + gap + d / 2
        elif side == "N":
            x, y = t, inner.y1 - gap - d / 2
        elif side == "W":
            x, y = inner.x0 + gap + d / 2, t
        else:
            x, y = inner.x1 - gap - d / 2, t
        rect = rotated_footprint(x, y, yaw, w, d)
        axis, line, _, _ = self.side_info(side)
        inward = 1.0 if side in ("S", "W") else -1.0
        depth0 = HALF + gap + d
        front_rect = (
            self._band(axis, line, inward, t - w / 2, t + w / 2, depth0, depth0 + front)
            if front > 0
            else rect
        )
        return Slot(side, t, x, y, yaw, rect, front_rect)

    def slots(
        self,
        w: float,
        d: float,
        front: float,
        tall: bool,
        sides: tuple[str, ...] = ("S", "E", "N", "W"),
        step: float = 0.05,
    ) -> list[Slot]:
        """All wall-backed poses for a w x d footprint that avoid openings (and windows if tall)."""
        out = []
        for side in sides:
            axis, line, lo, hi = self.side_info(side)
            blocked = self._open_parts(side) + self.door_parts(side)
            if tall:
                blocked += self.window_parts(side)
            n = int(math.floor((hi - lo - w) / step + 1e-6))
            for i in range(max(n + 1, 0)):
                t = lo + w / 2 + i * step
                if any(a < t + w / 2 and t - w / 2 < b for a, b in blocked):
                    continue
                out.append(self.slot(side, t, w, d, front))
        return out

    # ------------------------------------------------------------- checking
    def free(self, r: Rect, allow_reserved: bool = False) -> bool:
        i, j = self.cells(r)
        if (
            i.stop > self.interior.shape[0]
            or j.stop > self.interior.shape[1]
            or i.start >= i.stop
            or j.start >= j.stop
        ):
            return False
        if not self.interior[i, j].all() or self.solid[i, j].any():
            return False
        return allow_reserved or not self.reserved[i, j].any()

    def walkable(self) -> bool:
        """Doors connected and every object approachable in the robot's free space."""
        space = self.interior & ~self.solid
        dist = distance_transform_edt(np.pad(space, 1))[1:-1, 1:-1] * RES
        free = dist > CLEARANCE
        labels, _ = label(free)
        ids = {int(labels[s]) for s in self.seeds}
        if not ids or 0 in ids or len(ids) != 1:
            return False
        ok = labels == ids.pop()
        for p in self.placed:
            i, j = self.cells(
                Rect(
                    p.reach.x0 - APPROACH,
                    p.reach.y0 - APPROACH,
                    p.reach.x1 + APPROACH,
                    p.reach.y1 + APPROACH,
                )
            )
            if not ok[i, j].any():
                return False
        return True

    def place(
        self,
        model: Model,
        x: float,
        y: float,
        yaw: float,
        front: Rect | None = None,
        allow_reserved: bool = False,
    ) -> bool:
        """Put a floor-standing model at a pose if its footprint (and ``front``) are free and
        the room stays walkable; True when placed."""
        w, d = model.footprint
        rect = rotated_footprint(x, y, yaw, w, d)
        if not self.free(rect, allow_reserved) or (
            front is not None and front is not rect and not self.free(front, True)
        ):
            return False
        i, j = self.cells(rect)
        before = self.solid[i, j].copy()
        self.solid[i, j] = True
        self.placed.append(Placed(model, x, y, yaw, rect, rect))
        if not self.walkable():
            self.solid[i, j] = before
            self.placed.pop()
            return False
        if front is not None:
            self.reserved[self.cells(front)] = True
        self.reserved[i, j] = True
        return True

    def place_slot(self, model: Model, slot: Slot) -> bool:
        return self.place(model, slot.x, slot.y, slot.yaw, slot.front)

    def add(self, model: Model, x: float, y: float, yaw: float, reach: Rect) -> None:
        """Add a model without a footprint (on another object or on a wall)."""
        self.placed.append(Placed(model, x, y, yaw, None, reach))

    def first(self, model: Model, slots: list[Slot], rng: np.random.Generator) -> Slot | None:
        """Try ``slots`` in random order; place the model at the first that works."""
        for k in rng.permutation(len(slots)):
            if self.place_slot(model, slots[int(k)]):
                return slots[int(k)]
        return None


def place_all(
    pl: Placer, steps: list[tuple[Model, list[Slot]]], budget: int = 400
) -> list[Slot] | None:
    """Place each model at one of its candidate slots, in order, backtracking when a later
    model finds no room; gives up after ``budget`` placement attempts. Returns the chosen
    slots, or None (and the placer unchanged) when they do not all fit."""
    tries = 0
    chosen: list[Slot] = []

    def go(i: int) -> bool:
        nonlocal tries
        if i == len(steps):
            return True
        model, candidates = steps[i]
        for slot in candidates:
            if tries >= budget:
                return False
            tries += 1
            snap = pl.snapshot()
            if pl.place_slot(model, slot):
                chosen.append(slot)
                if go(i + 1):
                    return True
                chosen.pop()
                pl.restore(snap)
        return False

    return chosen if go(0) else None
