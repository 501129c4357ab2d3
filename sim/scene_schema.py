"""The schema of ``scene.json`` (:class:`sim.scene.SceneMeta` on disk), checked strictly.

Besides types and finite numbers: ids are unique, a room polygon encloses an area, an
object's ``room_id``, a room's ``parent`` and a door's rooms name rooms of the file, and
the bounds are a box with a positive extent. :func:`check_scene_json` returns the
validated model or raises :class:`~sim.errors.SceneError` with one line naming the file,
the item (``object 'obj_3' (objects[2])``) and the field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from clipnav.sim.errors import SceneError
from clipnav.sim.schema import (
    Finite,
    Loc,
    Name,
    Point2,
    Point3,
    Positive,
    Size3,
    Strict,
    check_header,
    problem,
    shown,
    validate,
)
from pydantic import Field

SCENE_FORMAT = "clipnav-scene"
SCENE_VERSION = 1
MIN_ROOM_AREA = 1e-6
"""Square metres: a room polygon with less area is degenerate (collinear points)."""

Polygon = Annotated[list[Point2], Field(min_length=3)]


class RoomModel(Strict):
    id: Name
    type: Name
    name: str
    polygon: Polygon
    floor_height: Finite = 0.0
    parent: Name | None = None


class ObjectModel(Strict):
    id: Name
    category: Name
    room_id: Name | None = None
    position: Point3
    size: Size3
    yaw: Finite = 0.0
    colors: list[str] = []


class DoorModel(Strict):
    id: Name
    rooms: Annotated[list[Name | None], Field(min_length=2, max_length=2)]
    position: Point2
    width: Positive


class SceneModel(Strict):
    format: Literal["clipnav-scene"]
    version: int = 1
    name: Annotated[str, Field(min_length=1, max_length=120)]
    source: str
    bounds: Annotated[list[Point2], Field(min_length=2, max_length=2)]
    rooms: list[RoomModel] = []
    objects: list[ObjectModel] = []
    doors: list[DoorModel] = []
    style: str | None = None
    seed: int | None = None
    geometry_only: bool = False
    up_axis: str = "z"
    units: str = "metres"
    extra: dict[str, Any] = {}


KINDS = {"rooms": "room", "objects": "object", "doors": "door"}


def _item_of(data: Any) -> Any:
    def item_of(loc: Loc) -> tuple[str, Loc]:
        if len(loc) >= 2 and loc[0] in KINDS and isinstance(loc[1], int):
            entries = data.get(loc[0]) if isinstance(data, dict) else None
            entry = entries[loc[1]] if isinstance(entries, list) and loc[1] < len(entries) else None
            ident = entry.get("id") if isinstance(entry, dict) else None
            where = f"{loc[0]}[{loc[1]}]"
            kind = KINDS[str(loc[0])]
            return (f"{kind} {ident!r} ({where})" if isinstance(ident, str) else where), loc[2:]
        return "", loc

    return item_of


def polygon_area(points: list[list[float]]) -> float:
    """Shoelace area of a polygon given as [[x, y], ...], square metres."""
    n = len(points)
    twice = sum(
        points[i][0] * points[(i + 1) % n][1] - points[(i + 1) % n][0] * points[i][1]
        for i in range(n)
    )
    return abs(twice) / 2.0


def _refs(model: SceneModel, source: str) -> None:
    """Ids unique; rooms that others name exist; polygons enclose area; bounds a box."""

    def fail(item: str, field: str, message: str) -> None:
        raise SceneError(problem(source, item, field, message))

    (x0, y0), (x1, y1) = model.bounds
    if not (x0 < x1 and y0 < y1):
        fail(
            "", "bounds", f"must be [[xmin, ymin], [xmax, ymax]] with min < max, got {model.bounds}"
        )
    for key in ("rooms", "objects", "doors"):
        seen: dict[str, int] = {}
        for i, entry in enumerate(getattr(model, key)):
            if entry.id in seen:
                fail(f"{KINDS[key]} {entry.id!r} ({key}[{i}])", "id",
                     f"repeats the id of {key}[{seen[entry.id]}]; ids must be unique")  # fmt: skip
            seen[entry.id] = i
    rooms = {r.id for r in model.rooms}
    known = f"rooms: {sorted(rooms)[:8]}" if rooms else "the file has no rooms"
    for i, r in enumerate(model.rooms):
        item = f"room {r.id!r} (rooms[{i}])"
        if polygon_area(r.polygon) < MIN_ROOM_AREA:
            fail(item, "polygon", f"encloses no area (degenerate), got {shown(r.polygon)}")
        if r.parent is not None and r.parent not in rooms:
            fail(item, "parent", f"names no room of this scene, got {r.parent!r}; {known}")
    for i, o in enumerate(model.objects):
        if o.room_id is not None and o.room_id not in rooms:
            fail(f"object {o.id!r} (objects[{i}])", "room_id",
                 f"names no room of this scene, got {o.room_id!r}; {known}")  # fmt: skip
    for i, d in enumerate(model.doors):
        for j, rid in enumerate(d.rooms):
            if rid is not None and rid not in rooms:
                fail(f"door {d.id!r} (doors[{i}])", f"rooms[{j}]",
                     f"names no room of this scene, got {rid!r}; {known}")  # fmt: skip


def check_scene_json(data: Any, source: str) -> SceneModel:
    """``data`` (the parsed scene.json of ``source``) checked whole; SceneError if not."""
    what = "clipnav scene.json"
    check_header(data, SCENE_FORMAT, SCENE_VERSION, source=source, error=SceneError, what=what)
    model = validate(SceneModel, data, source=source, error=SceneError, item_of=_item_of(data))
    _refs(model, source)
    return model


__all__ = ["SCENE_FORMAT", "SCENE_VERSION", "SceneModel", "check_scene_json"]
