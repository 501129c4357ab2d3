"""What a Matterport3D ``.house`` file (``house_segmentations/<scan>.house``) holds:
levels, regions, portals, panoramas, surfaces, categories, objects and segments, as frozen
records (Z up, metres, the frame of the raw Matterport mesh), with the room labels and the
scene.json ids they get. :mod:`sim.importer.house_parser` reads the file format. No
mujoco dependency, so episode import can use it before a scan is converted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.errors import ClipNavError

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
