"""Tiny scenes built inline for tests: a two-room house with a kitchen and a bedroom."""

from __future__ import annotations

from pathlib import Path

from clipnav.sim.geometry import Pose2D, polyline_length
from clipnav.sim.navmap import NavMap
from clipnav.sim.scene import Door, Room, SceneMeta, SceneObject, write_scene_dir
from clipnav.tools.episodes.episode import Episode, Goal, save_episodes

# (id, category, room, centre xyz, full size xyz, rgba)
OBJECTS = [
    ("obj_1", "sink", "room_1", (0.35, 3.4, 0.45), (0.6, 0.8, 0.9), "0.9 0.9 0.95 1"),
    ("obj_2", "bed", "room_2", (7.0, 2.0, 0.25), (1.8, 1.6, 0.5), "0.2 0.3 0.8 1"),
    ("obj_3", "lamp", "room_2", (7.7, 0.35, 0.6), (0.3, 0.3, 1.2), "0.95 0.85 0.3 1"),
]


def _box(name: str, pos: tuple[float, ...], half: tuple[float, ...], rgba: str) -> str:
    p = " ".join(f"{v:.3f}" for v in pos)
    s = " ".join(f"{v:.3f}" for v in half)
    return f'<geom name="{name}" type="box" size="{s}" pos="{p}" rgba="{rgba}"/>'


def house_xml() -> str:
    """8 x 4 m: kitchen x in [0, 4], bedroom x in [4, 8], a 1 m door at y in [1.5, 2.5]."""
    wall = "0.85 0.82 0.78 1"
    g = [
        _box("room_1/floor", (2, 2, -0.01), (2, 2, 0.01), "0.6 0.5 0.4 1"),
        _box("room_2/floor", (6, 2, -0.01), (2, 2, 0.01), "0.4 0.5 0.6 1"),
        _box("wall_0/a", (4, -0.05, 1.25), (4.1, 0.05, 1.25), wall),
        _box("wall_1/a", (4, 4.05, 1.25), (4.1, 0.05, 1.25), wall),
        _box("wall_2/a", (-0.05, 2, 1.25), (0.05, 2, 1.25), wall),
        _box("wall_3/a", (8.05, 2, 1.25), (0.05, 2, 1.25), wall),
        _box("wall_4/a", (4, 0.75, 1.25), (0.05, 0.75, 1.25), wall),
        _box("wall_4/b", (4, 3.25, 1.25), (0.05, 0.75, 1.25), wall),
    ]
    for oid, _, _, c, size, rgba in OBJECTS:
        g.append(_box(f"{oid}/body", c, tuple(v / 2 for v in size), rgba))
    body = '<light pos="2 2 3" dir="0 0 -1"/><light pos="6 2 3" dir="0 0 -1"/>' + "".join(g)
    return (
        '<mujoco><visual><global offwidth="640" offheight="480"/></visual>'
        f'<include file="robot.xml"/><worldbody>{body}</worldbody></mujoco>'
    )


def house_meta() -> SceneMeta:
    rooms = (
        Room("room_1", "kitchen", "kitchen", ((0, 0), (4, 0), (4, 4), (0, 4))),
        Room("room_2", "bedroom", "bedroom 1", ((4, 0), (8, 0), (8, 4), (4, 4))),
    )
    objects = tuple(
        SceneObject(oid, cat, room, c, size, 0.0, ("white",))
        for oid, cat, room, c, size, _ in OBJECTS
    )
    doors = (Door("door_0", ("room_1", "room_2"), (4.0, 2.0), 1.0),)
    return SceneMeta(
        name="house",
        source="apartment",
        bounds=((0, 0), (8, 4)),
        rooms=rooms,
        objects=objects,
        doors=doors,
        style="A",
    )


def write_house(directory: Path) -> Path:
    write_scene_dir(directory, house_xml(), house_meta())
    return directory


def house_episodes(directory: Path, navmap: NavMap) -> list[Episode]:
    """Two episodes from the kitchen: to the bed (through the door) and to the sink."""
    specs = [
        ("house_000", "Go to the bedroom and make the bed.", "obj_2", (5.6, 2.0)),
        ("house_001", "Go to the kitchen and clean the sink.", "obj_1", (1.2, 3.2)),
    ]
    meta = house_meta()
    start = Pose2D(1.5, 1.0, 0.0)
    eps = []
    for eid, text, oid, point in specs:
        obj = meta.object(oid)
        path = navmap.shortest_path(start.xy, point)
        eps.append(
            Episode(
                id=eid,
                scene="house",
                split="seen",
                instruction=text,
                start=start,
                goal=Goal(oid, obj.category, obj.room_id, obj.position, obj.size, 0.0, 1.5, point),
                reference_path=tuple((float(x), float(y)) for x, y in path),
                shortest_path_length=polyline_length(path),
            )
        )
    save_episodes(directory / "episodes.json", "house", eps)
    return eps
