"""``.house`` semantics on an imported scan: rooms, objects, and who owns each triangle.

A scan is one mesh, so objects get geoms by *splitting the mesh*: a triangle belongs to
the smallest ``.house`` object box that holds its centroid (boxes grown by
:data:`BOX_MARGIN`; floor triangles under furniture excepted), else to the smallest region
(z range of its box grown by 0.2 m, inside its floor polygon or within
:data:`WALL_TOLERANCE` of it), else to ``scan``. Geoms are then named ``obj_12/m3``,
``room_4/m3``, ``scan/m3`` (material 3), so the semantic oracle's segmentation, the
visibility ray casts and the success check see the object's real triangles: no proxy
geometry is drawn or hit. Structural categories (walls, floors, ceilings, void,
unlabeled) are left out of the objects; their triangles go to the room.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.house import House, HouseObject, HouseRegion, object_id, room_id
from clipnav.sim.importer.levels import Level, level_of_height
from clipnav.sim.importer.mesh import Surface, compact
from clipnav.sim.scene import Door, Room, SceneObject

BOX_MARGIN = 0.03
"""Metres added to every half-size of an object box when assigning triangles."""
WALL_TOLERANCE = 0.15
"""Metres outside a region's outline that still belong to it (its walls)."""
FLOOR_BAND = 0.05
"""Upward triangles within this many metres of the level's floor are floor, not object."""
EXTENT_OVERLAP = 0.5
"""The .house and mesh XY boxes must overlap by this fraction of the smaller one."""


def check_extent(house: House, lo: np.ndarray, hi: np.ndarray, source: str) -> None:
    """Raise :class:`ScanImportError` when the .house does not cover the mesh: their XY
    boxes overlap by less than :data:`EXTENT_OVERLAP` of the smaller, or their z ranges
    are disjoint. ``lo``/``hi``: the mesh's (3,) bounds in the .house frame, metres."""
    (hx0, hy0, hz0), (hx1, hy1, hz1) = house.extent
    ox = max(0.0, min(hi[0], hx1) - max(lo[0], hx0))
    oy = max(0.0, min(hi[1], hy1) - max(lo[1], hy0))
    smaller = min((hi[0] - lo[0]) * (hi[1] - lo[1]), (hx1 - hx0) * (hy1 - hy0))
    z_apart = hz1 < lo[2] or hi[2] < hz0
    if smaller <= 0 or ox * oy < EXTENT_OVERLAP * smaller or z_apart:
        raise ScanImportError(
            f"{source} does not match the mesh: the .house spans x [{hx0:.2f}, {hx1:.2f}], "
            f"y [{hy0:.2f}, {hy1:.2f}], z [{hz0:.2f}, {hz1:.2f}] m but the mesh spans "
            f"x [{lo[0]:.2f}, {hi[0]:.2f}], y [{lo[1]:.2f}, {hi[1]:.2f}], "
            f"z [{lo[2]:.2f}, {hi[2]:.2f}] m. Is it the same scan? A habitat .glb needs "
            "--up y; a mesh in other units needs --scale"
        )


def _region_level(region: HouseRegion, levels: tuple[Level, ...]) -> int:
    return level_of_height(levels, region.bbox[0][2] + 0.1)


def numbered_names(types: list[str]) -> list[str]:
    """Room names: the type, numbered in order when it repeats ("bedroom 2")."""
    counts = Counter(types)
    seen: Counter[str] = Counter()
    names = []
    for t in types:
        seen[t] += 1
        names.append(t if counts[t] == 1 else f"{t} {seen[t]}")
    return names


def house_rooms(
    house: House, levels: tuple[Level, ...], level: int | None, z_shift: float
) -> tuple[Room, ...]:
    """Rooms of the regions on ``level`` (all when None), z moved by ``-z_shift``.

    Names: the type, numbered when it repeats ("bedroom 2"), in region order."""
    regions = [r for r in house.regions if level is None or _region_level(r, levels) == level]
    names = numbered_names([r.room_type for r in regions])
    rooms = []
    for r, name in zip(regions, names, strict=True):
        poly = house.region_polygon(r)
        rooms.append(
            Room(
                id=room_id(r.index),
                type=r.room_type,
                name=name,
                polygon=tuple((round(float(x), 4), round(float(y), 4)) for x, y in poly),
                floor_height=round(r.bbox[0][2] - z_shift, 4),
            )
        )
    return tuple(rooms)


def house_objects(
    house: House,
    rooms: tuple[Room, ...],
    levels: tuple[Level, ...],
    level: int | None,
    z_shift: float,
) -> tuple[tuple[SceneObject, ...], list[HouseObject], int]:
    """(scene objects, their .house objects, structural objects left out) on ``level``."""
    kept_rooms = {r.id for r in rooms}
    objects, sources, structural = [], [], 0
    for o in house.objects:
        if house.is_structural(o):
            structural += 1
            continue
        rid = room_id(o.region_index) if o.region_index >= 0 else None
        if level is not None:
            on_level = rid in kept_rooms if rid else level_of_height(levels, o.center[2]) == level
            if not on_level:
                continue
        (x, y, z), size, yaw = o.gravity_box()
        objects.append(
            SceneObject(
                id=object_id(o.index),
                category=house.category_name(o),
                room_id=rid if rid in kept_rooms else None,
                position=(round(x, 4), round(y, 4), round(z - z_shift, 4)),
                size=(round(size[0], 4), round(size[1], 4), round(size[2], 4)),
                yaw=round(yaw, 6),
            )
        )
        sources.append(o)
    return tuple(objects), sources, structural


def _in_polygon(points: np.ndarray, poly: np.ndarray, tolerance: float) -> np.ndarray:
    """(N,) bool: points (N, 2) inside the polygon (M, 2) by the even-odd rule, or within
    ``tolerance`` metres of its outline (walls lie on region boundaries)."""
    inside = np.zeros(len(points), dtype=bool)
    close = np.zeros(len(points), dtype=bool)
    x, y = points[:, 0], points[:, 1]
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        (x0, y0), (x1, y1) = a, b
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
        edge = b - a
        t = np.clip(((points - a) @ edge) / max(float(edge @ edge), 1e-18), 0.0, 1.0)
        close |= np.linalg.norm(points - (a + t[:, None] * edge), axis=1) <= tolerance
    return inside | close


def assign_owners(
    surfaces: list[Surface],
    house: House,
    objects: list[HouseObject],
    rooms: tuple[Room, ...],
    z_shift: float,
) -> list[Surface]:
    """Split every surface by owner (module docstring); vertices are in the shifted frame."""
    tri = np.concatenate([s.vertices[s.faces] for s in surfaces])  # [T, 3 corners, xyz]
    centroids = tri.mean(axis=1)
    normal_z = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal_z = normal_z[:, 2] / np.maximum(np.linalg.norm(normal_z, axis=1), 1e-18)
    on_floor = (normal_z > 0.9) & (np.abs(centroids[:, 2]) < FLOOR_BAND)
    centroids[:, 2] += z_shift  # back to the .house frame
    owner = np.full(len(centroids), -1, dtype=np.int64)
    names: list[str] = []
    order = np.argsort(centroids[:, 0])
    xs = centroids[order, 0]

    def near(lo_x: float, hi_x: float) -> np.ndarray:
        """Indices of the centroids with x in [lo_x, hi_x] (a sorted-x prefilter)."""
        a, b = np.searchsorted(xs, lo_x), np.searchsorted(xs, hi_x, side="right")
        return order[a:b]

    by_region = {r.index: r for r in house.regions}
    for room in sorted(rooms, key=lambda r: -r.area):
        region = by_region[int(room.id.split("_")[1])]
        (x0, y0, z0), (x1, y1, z1) = region.bbox
        idx = near(x0 - WALL_TOLERANCE, x1 + WALL_TOLERANCE)
        p = centroids[idx]
        ok = (p[:, 2] >= z0 - 0.2) & (p[:, 2] <= z1 + 0.2)
        ok &= (p[:, 1] >= y0 - WALL_TOLERANCE) & (p[:, 1] <= y1 + WALL_TOLERANCE)
        ok[ok] = _in_polygon(p[ok, :2], house.region_polygon(region), WALL_TOLERANCE)
        owner[idx[ok]] = len(names)
        names.append(room.id)
    for o in sorted(objects, key=lambda o: -float(np.prod(o.radii))):
        axes, centre = o.axes, np.asarray(o.center)
        half = np.asarray(o.radii) + BOX_MARGIN
        reach = np.abs(axes.T) @ half  # (3,) half-extent of the box along world x, y, z
        idx = near(centre[0] - reach[0], centre[0] + reach[0])
        ok = np.all(np.abs((centroids[idx] - centre) @ axes.T) <= half, axis=1)
        if 2 * o.radii[int(np.argmax(np.abs(axes[:, 2])))] > 0.15:
            ok &= ~on_floor[idx]  # the floor under a table stays the room's
        owner[idx[ok]] = len(names)
        names.append(object_id(o.index))
    out: list[Surface] = []
    start = 0
    for s in surfaces:
        codes = owner[start : start + len(s.faces)]
        start += len(s.faces)
        for code in np.unique(codes):
            part = Surface(
                material=s.material,
                vertices=s.vertices,
                faces=s.faces[codes == code],
                uv=s.uv,
                owner=names[code] if code >= 0 else "scan",
            )
            out.append(compact(part))
    if not out:
        raise ScanImportError("no triangles left after assigning them to .house objects")
    return out


def house_doors(house: House, rooms: tuple[Room, ...]) -> tuple[Door, ...]:
    """Doors from the portals touching a kept room: centre of the portal's box, width its
    longer horizontal side (metres); a room not kept (another level) becomes None."""
    kept = {r.id for r in rooms}
    doors = []
    for p in house.portals:
        a, b = room_id(p.region0), room_id(p.region1)
        if a not in kept and b not in kept:
            continue
        (x0, y0, _), (x1, y1, _) = p.bbox
        doors.append(
            Door(
                id=f"door_{p.index}",
                rooms=(a if a in kept else None, b if b in kept else None),
                position=(round((x0 + x1) / 2, 4), round((y0 + y1) / 2, 4)),
                width=round(max(abs(x1 - x0), abs(y1 - y0)), 4),
            )
        )
    return tuple(doors)
