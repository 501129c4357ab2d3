"""Floors, ceilings and walls with door and window openings (frames: openings.py).

Each room edge gets its own wall slab, half the wall thickness deep, on the room's side
of the centre line, in the room's wall finish; on outer edges the room's slab is the whole
wall thickness. So a wall between a bathroom and a bedroom shows tiles on one face and
paint on the other.
Slabs are boxes turned so that their large faces are local z (2D textures tile on local
x-y). Geom names: ``room_N/floor``, ``room_N/ceiling``, ``wall_N/...``, ``door_N/...``,
``window_N/...``. Heights are metres above the floor (z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

from clipnav.sim.apartment.materials import Palette
from clipnav.sim.apartment.mjcf import GROUP_STRUCTURE, Geom
from clipnav.sim.apartment.openings import FRAME, door_geoms, front_door_geoms, panel, window_geoms
from clipnav.sim.apartment.plan import (
    DOOR_HEIGHT,
    JAMB,
    WALL_HEIGHT,
    WALL_THICKNESS,
    DoorPlan,
    FloorPlan,
    RoomPlan,
    WindowPlan,
    polygon_edges,
)

HALF = WALL_THICKNESS / 2.0
SLAB = HALF / 2.0
"""Half-depth of one slab (each slab is half a wall), metres."""
EPS = 1e-6


@dataclass(frozen=True)
class Opening:
    """A hole in a wall slab: along-wall interval [lo, hi] and heights [z0, z1], metres."""

    lo: float
    hi: float
    z0: float
    z1: float


def _pieces(
    name: str,
    axis: str,
    line: float,
    offset: float,
    lo: float,
    hi: float,
    openings: list[Opening],
    material: str,
    depth: float = SLAB,
) -> list[Geom]:
    """Cut ``openings`` out of the slab [lo, hi] x [0, WALL_HEIGHT]."""
    out: list[Geom] = []
    cur = lo
    k = 0

    def add(a: float, b: float, z0: float, z1: float) -> None:
        nonlocal k
        if b - a > 1e-4 and z1 - z0 > 1e-4:
            out.append(panel(f"{name}/s{k}", axis, line, offset, (a, b), (z0, z1), depth, material))
            k += 1

    for op in sorted(openings, key=lambda o: o.lo):
        add(cur, op.lo, 0.0, WALL_HEIGHT)
        add(op.lo, op.hi, 0.0, op.z0)
        add(op.lo, op.hi, op.z1, WALL_HEIGHT)
        cur = op.hi
    add(cur, hi, 0.0, WALL_HEIGHT)
    return out


def _on_line(
    axis: str, line: float, lo: float, hi: float, other_axis: str, other_line: float, centre: float
) -> bool:
    return axis == other_axis and abs(line - other_line) < EPS and lo - EPS < centre < hi + EPS


def door_opening(d: DoorPlan) -> Opening:
    """The wall hole of a door: its clear width plus the jambs, up to the head."""
    return Opening(
        d.centre - d.width / 2 - JAMB, d.centre + d.width / 2 + JAMB, 0.0, DOOR_HEIGHT + JAMB
    )


def window_opening(w: WindowPlan) -> Opening:
    """The wall hole of a window: its glass width plus the frame."""
    return Opening(w.centre - w.width / 2 - FRAME, w.centre + w.width / 2 + FRAME, w.sill, w.top)


class StructureBuilder:
    """Builds the structural geoms of a plan with the wall finishes chosen per room."""

    def __init__(
        self,
        plan: FloorPlan,
        palette: Palette,
        wall_material: dict[str, str],
        floor_material: dict[str, str],
    ) -> None:
        self.plan = plan
        self.palette = palette
        self.wall_material = wall_material
        self.floor_material = floor_material
        self.geoms: list[Geom] = []
        self._wall_count = 0

    def build(self) -> list[Geom]:
        for room in self.plan.rooms:
            self._floor_and_ceiling(room)
            self._room_walls(room)
        for i, door in enumerate(self.plan.doors):
            if door.b is not None:
                self.geoms += door_geoms(f"door_{i}", door, self.plan, self.palette)
        return self.geoms

    def _next_wall(self) -> str:
        name = f"wall_{self._wall_count}"
        self._wall_count += 1
        return name

    def _floor_and_ceiling(self, room: RoomPlan) -> None:
        ceiling = self.palette.special("ceiling")
        for k, r in enumerate(room.rects):
            suffix = "" if k == 0 else f"_{k}"
            cx, cy = r.centre
            self.geoms.append(
                Geom(
                    f"{room.key}/floor{suffix}",
                    "box",
                    (r.w / 2, r.h / 2, 0.01),
                    (cx, cy, -0.01),
                    self.floor_material[room.key],
                    GROUP_STRUCTURE,
                )
            )
            self.geoms.append(
                Geom(
                    f"{room.key}/ceiling{suffix}",
                    "box",
                    (r.w / 2, r.h / 2, 0.01),
                    (cx, cy, WALL_HEIGHT + 0.01),
                    ceiling,
                    GROUP_STRUCTURE,
                    False,
                )
            )
        main = room.rects[0]
        cx, cy = main.centre
        self.geoms.append(
            Geom(
                f"{room.key}/ceiling_lamp",
                "box",
                (0.2, 0.2, 0.012),
                (cx, cy, WALL_HEIGHT - 0.012),
                self.palette.special("ceiling_lamp"),
                GROUP_STRUCTURE,
                False,
            )
        )

    def _room_walls(self, room: RoomPlan) -> None:
        fp = self.plan.footprint
        poly = room.polygon
        edges = polygon_edges(poly)
        for i, (p, q) in enumerate(edges):
            axis = "x" if abs(p[1] - q[1]) < EPS else "y"
            d = (q[0] - p[0], q[1] - p[1])
            length = abs(d[0]) + abs(d[1])
            ux, uy = d[0] / length, d[1] / length
            nx, ny = -uy, ux
            line = p[1] if axis == "x" else p[0]
            normal = ny if axis == "x" else nx
            lo, hi = (
                (min(p[0], q[0]), max(p[0], q[0]))
                if axis == "x"
                else (min(p[1], q[1]), max(p[1], q[1]))
            )
            nxt = edges[(i + 1) % len(edges)]
            dn = (nxt[1][0] - nxt[0][0], nxt[1][1] - nxt[0][1])
            if d[0] * dn[1] - d[1] * dn[0] < 0:  # reflex corner at q: close the notch
                if (ux if axis == "x" else uy) > 0:
                    hi += HALF
                else:
                    lo -= HALF
            openings, windows, front = self._openings_on(room, axis, line, lo, hi)
            name = self._next_wall()
            material = self.wall_material[room.key]
            outer = (axis == "x" and (abs(line - fp.y0) < EPS or abs(line - fp.y1) < EPS)) or (
                axis == "y" and (abs(line - fp.x0) < EPS or abs(line - fp.x1) < EPS)
            )
            if outer:
                # The whole wall thickness, closed round the footprint's corners.
                ends = (fp.x0, fp.x1) if axis == "x" else (fp.y0, fp.y1)
                lo -= HALF if abs(lo - ends[0]) < EPS else 0.0
                hi += HALF if abs(hi - ends[1]) < EPS else 0.0
                self.geoms += _pieces(name, axis, line, 0.0, lo, hi, openings, material, HALF)
            else:
                self.geoms += _pieces(name, axis, line, normal * SLAB, lo, hi, openings, material)
            for w in windows:
                self.geoms += window_geoms(
                    f"window_{self.plan.windows.index(w)}", w, normal, self.palette
                )
            if front is not None:
                self.geoms += front_door_geoms(name, front, normal, self.palette)

    def _openings_on(
        self, room: RoomPlan, axis: str, line: float, lo: float, hi: float
    ) -> tuple[list[Opening], list[WindowPlan], DoorPlan | None]:
        openings: list[Opening] = []
        windows: list[WindowPlan] = []
        front = None
        for d in self.plan.doors:
            if room.key in (d.a, d.b) and _on_line(axis, line, lo, hi, d.axis, d.line, d.centre):
                if d.b is None:
                    front = d
                else:
                    openings.append(door_opening(d))
        for w in self.plan.windows:
            if w.room == room.key and _on_line(axis, line, lo, hi, w.axis, w.line, w.centre):
                openings.append(window_opening(w))
                windows.append(w)
        return openings, windows, front
