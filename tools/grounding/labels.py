"""What one rendered view shows, from its segmentation and scene.json.

A view's record keeps the camera's room and the pixel share of every labelled thing it
shows (rooms through their floor and ceiling geoms, objects through all their geoms), so
captions, ground truth and the oracle's score all derive from the same numbers.

Ground truth ("does the view show X?") is three-valued: True, False, or None where the
view shows a little of X (between ``absent_share`` and ``min_share``), which counts as
neither and is left out of AUC and top-1.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.geometry import point_in_polygon
from clipnav.sim.scene import SceneMeta

MIN_OBJECT_SHARE = 0.03
"""An object counts as shown when its geoms cover at least this fraction of the view."""
ABSENT_SHARE = 0.002
"""Below this share a thing counts as absent (in between: neither shown nor absent)."""
ROOM_OTHER_SHARE = 0.15
"""Another room seen through a door counts as shown at this share of floor and ceiling."""
ROOM_MIN_SHARE = 0.05
"""The camera's own room counts as shown when its floor and ceiling cover this share (a
close-up of a bare wall shows no room: walls carry no room label, and in one style every
room type draws its paint from the same colours)."""
KEEP_SHARE = 0.0005
"""Shares below this are not stored."""


SURFACES: tuple[str, ...] = ("other", "wall", "floor", "ceiling", "trim")
_ROOM_SURFACE = re.compile(r"(floor|ceiling)(_\d+)?")
"""Surface classes of a view's pixels (their index is the class id): the structure that
captions never name a colour of, so training may repaint it (``grounding-train --repaint``)."""


def surface_of(geom_name: str) -> int:
    """The :data:`SURFACES` id of a generated scene's geom by its name
    (:mod:`sim.apartment.structure`, :mod:`sim.apartment.openings`):
    - "wall": wall slabs ("wall_3/s0");
    - "floor" / "ceiling": a room's floor and ceiling rectangles ("room_1/floor",
      "room_1/ceiling_1"), not its lamp ("room_1/ceiling_lamp");
    - "trim": doors, door and window frames ("door_0/jamb_1", "door_0/leaf",
      "window_2/stile_0", the front door "wall_5/front_frame_0", "wall_5/front_door");
    - "other": everything else (objects, lamps, pictures, handles, window panes, the robot,
      imported meshes)."""
    prefix, _, part = geom_name.partition("/")
    if "handle" in part or part.startswith("pane"):
        return 0
    if prefix.startswith("wall_"):
        return 4 if part.startswith("front_") else 1
    if prefix.startswith("room_") and _ROOM_SURFACE.fullmatch(part):
        return 2 if part.startswith("floor") else 3
    if prefix.startswith(("door_", "window_")):
        return 4
    return 0


def surface_masks(segmentation: np.ndarray, geom_surface: np.ndarray, size: int) -> np.ndarray:
    """(n_views, size, size) uint8 surface ids from (n_views, H, W) geom ids (-1
    background) and ``geom_surface`` ((ngeom,) ids), sampled at the nearest pixel."""
    if segmentation.ndim != 3:
        raise LabelError(f"segmentation must be (n_views, H, W), got {segmentation.shape}")
    _, h, w = segmentation.shape
    rows = ((np.arange(size) + 0.5) * h / size).astype(np.int64)
    cols = ((np.arange(size) + 0.5) * w / size).astype(np.int64)
    seg = segmentation[:, rows][:, :, cols]
    lookup = np.concatenate([[0], geom_surface]).astype(np.uint8)  # -1 -> "other"
    return lookup[seg + 1]


class LabelError(ClipNavError):
    """A view record or label table is malformed."""


@dataclass(frozen=True)
class Thing:
    """A labelled thing of a scene: a room (kind "room", name = its type) or an object
    (kind "object", name = its category, colours = its colour words, room = the id of the
    room it stands in, None where unknown)."""

    id: str
    kind: str
    name: str
    colors: tuple[str, ...] = ()
    room: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("room", "object"):
            raise LabelError(f"thing kind must be 'room' or 'object', got {self.kind!r}")


def things_of(meta: SceneMeta) -> dict[str, Thing]:
    """Every room and object of a scene, by scene.json id."""
    out: dict[str, Thing] = {}
    for r in meta.rooms:
        out[r.id] = Thing(r.id, "room", r.type)
    for o in meta.objects:
        out[o.id] = Thing(o.id, "object", o.category, tuple(o.colors), o.room_id)
    return out


def room_at(meta: SceneMeta, xy: np.ndarray) -> str | None:
    """Id of the room whose polygon holds ``xy`` (metres), smallest first; None outside."""
    inside = [r for r in meta.rooms if point_in_polygon(np.asarray(xy), r.polygon_array)]
    if not inside:
        return None
    return min(inside, key=lambda r: r.area).id


def label_shares(
    segmentation: np.ndarray, geom_label: Mapping[int, str], keep: float = KEEP_SHARE
) -> list[dict[str, float]]:
    """Per view, ``{thing id: pixel share}`` from (n_views, H, W) geom ids (-1 background)
    and the thing id of each labelled geom; shares below ``keep`` are dropped."""
    if segmentation.ndim != 3:
        raise LabelError(f"segmentation must be (n_views, H, W), got {segmentation.shape}")
    out = []
    pixels = float(segmentation.shape[1] * segmentation.shape[2])
    for view in segmentation:
        ids, counts = np.unique(view, return_counts=True)
        shares: dict[str, float] = {}
        for g, c in zip(ids.tolist(), counts.tolist(), strict=True):
            thing = geom_label.get(int(g))
            if thing is not None:
                shares[thing] = shares.get(thing, 0.0) + c / pixels
        out.append({k: round(v, 5) for k, v in sorted(shares.items()) if v >= keep})
    return out


@dataclass(frozen=True)
class ViewRecord:
    """One view: scene name, camera name, pose (x, y metres, yaw radians of the base),
    the room the camera stands in (None outside every room) and thing shares."""

    scene: str
    camera: str
    pose: tuple[float, float, float]
    camera_room: str | None
    shares: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "camera": self.camera,
            "pose": list(self.pose),
            "camera_room": self.camera_room,
            "shares": dict(self.shares),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> ViewRecord:
        try:
            x, y, yaw = (float(v) for v in d["pose"])
            return cls(
                scene=str(d["scene"]),
                camera=str(d["camera"]),
                pose=(x, y, yaw),
                camera_room=None if d["camera_room"] is None else str(d["camera_room"]),
                shares={str(k): float(v) for k, v in d["shares"].items()},
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise LabelError(f"malformed view record {dict(d)!r}: {exc!r}") from None


@dataclass(frozen=True)
class Query:
    """A thing to look for: a room type, an object category, optionally with a colour."""

    kind: str
    name: str
    color: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("room", "object"):
            raise ConfigError(f"query kind must be 'room' or 'object', got {self.kind!r}")
        if self.kind == "room" and self.color is not None:
            raise ConfigError("a room query has no colour")


def _share(view: ViewRecord, things: Mapping[str, Thing], query: Query) -> float:
    total = 0.0
    for tid, s in view.shares.items():
        t = things.get(tid)
        if t is None or t.kind != query.kind or t.name != query.name:
            continue
        if query.color is None or query.color in t.colors:
            total += s
    return total


def shows(
    view: ViewRecord,
    things: Mapping[str, Thing],
    query: Query,
    min_share: float = MIN_OBJECT_SHARE,
    absent_share: float = ABSENT_SHARE,
) -> bool | None:
    """Ground truth: True, False, or None (shows a little, counts as neither).

    Rooms: True when the camera stands in a room of that type and its floor and ceiling
    cover ``ROOM_MIN_SHARE`` of the view, or that type's floor and ceiling cover
    ``ROOM_OTHER_SHARE`` (seen through a door); False when the camera is not in a room of
    that type and they cover less than ``absent_share``. Objects (with colour: an object
    of that category that has the colour): True at ``min_share`` or more, False below
    ``absent_share``.
    """
    share = _share(view, things, query)
    if query.kind == "room":
        here = things.get(view.camera_room or "")
        inside = here is not None and here.name == query.name
        if share >= ROOM_OTHER_SHARE or (inside and share >= ROOM_MIN_SHARE):
            return True
        return False if share < absent_share and not inside else None
    if share >= min_share:
        return True
    return False if share < absent_share else None
