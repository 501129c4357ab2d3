"""Scene directories: ``scene.xml`` + ``robot.xml`` + ``scene.json`` + ``assets/``.

A scene directory is what every producer (apartment generator, scan importer) writes and
what the simulator loads. ``scene.json`` carries the semantics (rooms, objects, doors);
geom names carry the ids (``obj_17/frame`` belongs to object ``obj_17``).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from clipnav.sim.errors import SceneError
from clipnav.sim.robot import RobotConfig, robot_xml

SCENE_FORMAT = "clipnav-scene"
SCENE_VERSION = 1
ROOM_TYPES: tuple[str, ...] = (
    "living room",
    "kitchen",
    "bedroom",
    "bathroom",
    "dining room",
    "office",
    "hallway",
)
STRUCTURAL_PREFIXES: tuple[str, ...] = ("wall_", "door_", "window_")


@dataclass(frozen=True)
class Room:
    """A room: ``polygon`` is (N, 2) metres, counter-clockwise; ``parent`` for en-suites."""

    id: str
    type: str
    name: str
    polygon: tuple[tuple[float, float], ...]
    floor_height: float = 0.0
    parent: str | None = None

    def __post_init__(self) -> None:
        if len(self.polygon) < 3:
            raise SceneError(f"room {self.id!r} polygon needs >= 3 points, got {len(self.polygon)}")

    @property
    def polygon_array(self) -> np.ndarray:
        """(N, 2) float64, metres."""
        return np.asarray(self.polygon, dtype=np.float64)

    @property
    def area(self) -> float:
        """Shoelace area, square metres."""
        p = self.polygon_array
        x, y = p[:, 0], p[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)

    @property
    def centroid(self) -> np.ndarray:
        """Mean of the polygon's vertices, (2,) metres (rooms are convex-ish rectangles)."""
        return self.polygon_array.mean(axis=0)


@dataclass(frozen=True)
class SceneObject:
    """An object: box centre ``position`` (x, y, z) and full ``size`` (sx, sy, sz), metres."""

    id: str
    category: str
    room_id: str | None
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    colors: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len(self.position) != 3 or len(self.size) != 3:
            raise SceneError(f"object {self.id!r}: position and size need 3 values each")


@dataclass(frozen=True)
class Door:
    """A doorway between two rooms (or a room and outside: ``None``); width in metres."""

    id: str
    rooms: tuple[str | None, str | None]
    position: tuple[float, float]
    width: float


@dataclass(frozen=True)
class SceneMeta:
    """Everything in ``scene.json``."""

    name: str
    source: str
    bounds: tuple[tuple[float, float], tuple[float, float]]
    rooms: tuple[Room, ...] = ()
    objects: tuple[SceneObject, ...] = ()
    doors: tuple[Door, ...] = ()
    style: str | None = None
    seed: int | None = None
    geometry_only: bool = False
    up_axis: str = "z"
    units: str = "metres"
    extra: dict[str, Any] = field(default_factory=dict)

    def room(self, room_id: str) -> Room:
        for room in self.rooms:
            if room.id == room_id:
                return room
        raise SceneError(f"no room {room_id!r}; rooms: {[r.id for r in self.rooms]}")

    def object(self, object_id: str) -> SceneObject:
        for obj in self.objects:
            if obj.id == object_id:
                return obj
        raise SceneError(f"no object {object_id!r} in scene {self.name!r}")

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        out: dict[str, Any] = {"format": SCENE_FORMAT, "version": SCENE_VERSION}
        out.update(d)
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SceneMeta:
        if data.get("format") != SCENE_FORMAT:
            raise SceneError(f"not a clipnav scene.json (format={data.get('format')!r})")
        if data.get("version") != SCENE_VERSION:
            raise SceneError(
                f"scene.json version {data.get('version')!r} unsupported; expected {SCENE_VERSION}"
            )
        try:
            rooms = tuple(
                Room(
                    id=r["id"],
                    type=r["type"],
                    name=r["name"],
                    polygon=tuple((float(x), float(y)) for x, y in r["polygon"]),
                    floor_height=float(r.get("floor_height", 0.0)),
                    parent=r.get("parent"),
                )
                for r in data.get("rooms", [])
            )
            objects = tuple(
                SceneObject(
                    id=o["id"],
                    category=o["category"],
                    room_id=o.get("room_id"),
                    position=tuple(float(v) for v in o["position"]),  # type: ignore[arg-type]
                    size=tuple(float(v) for v in o["size"]),  # type: ignore[arg-type]
                    yaw=float(o.get("yaw", 0.0)),
                    colors=tuple(o.get("colors", ())),
                )
                for o in data.get("objects", [])
            )
            doors = tuple(
                Door(
                    id=d["id"],
                    rooms=(d["rooms"][0], d["rooms"][1]),
                    position=(float(d["position"][0]), float(d["position"][1])),
                    width=float(d["width"]),
                )
                for d in data.get("doors", [])
            )
            (x0, y0), (x1, y1) = data["bounds"]
            return cls(
                name=data["name"],
                source=data["source"],
                bounds=((float(x0), float(y0)), (float(x1), float(y1))),
                rooms=rooms,
                objects=objects,
                doors=doors,
                style=data.get("style"),
                seed=data.get("seed"),
                geometry_only=bool(data.get("geometry_only", False)),
                up_axis=data.get("up_axis", "z"),
                units=data.get("units", "metres"),
                extra=dict(data.get("extra", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"scene.json is malformed: {exc!r}") from exc


@dataclass
class Scene:
    """A loaded scene: the compiled model and its metadata."""

    directory: Path
    meta: SceneMeta
    model: mujoco.MjModel
    robot: RobotConfig

    def label_of_geom(self, geom_id: int) -> str | None:
        """The scene.json id (or structural prefix like ``wall``) that a geom belongs to."""
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom_id)
        if not name:
            return None
        return name.split("/", 1)[0]


def write_scene_dir(
    directory: Path,
    scene_xml: str,
    meta: SceneMeta,
    robot: RobotConfig | None = None,
) -> None:
    """Write ``scene.xml``, ``robot.xml`` and ``scene.json`` into ``directory``.

    Assets must already be under ``directory/assets``. The written XML is compiled as a
    self-check; a scene that does not compile raises :class:`SceneError`.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "scene.xml").write_text(scene_xml)
    (directory / "robot.xml").write_text(robot_xml(robot or RobotConfig()))
    (directory / "scene.json").write_text(json.dumps(meta.to_json(), indent=1) + "\n")
    try:
        mujoco.MjModel.from_xml_path(str(directory / "scene.xml"))
    except ValueError as exc:
        raise SceneError(f"written scene {directory} does not compile: {exc}") from exc


def load_meta(directory: Path) -> SceneMeta:
    path = Path(directory) / "scene.json"
    if not path.is_file():
        raise SceneError(
            f"{directory} is not a scene directory (no scene.json); build one with "
            "`clipnav apartment --seed 0 --out DIR`"
        )
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path} is not valid JSON: {exc}") from exc
    return SceneMeta.from_json(data)


def load_scene(directory: Path | str, robot: RobotConfig | None = None) -> Scene:
    """Compile a scene directory, optionally with a different robot than its ``robot.xml``."""
    directory = Path(directory)
    meta = load_meta(directory)
    xml_path = directory / "scene.xml"
    if not xml_path.is_file():
        raise SceneError(f"{directory} has scene.json but no scene.xml")
    robot = robot or RobotConfig()
    try:
        # robot.xml is resolved through the asset dictionary first, so the robot built
        # from `robot` replaces the file on disk; other assets load from the directory.
        spec_text = xml_path.read_text()
        model = _compile_with_robot(spec_text, directory, robot)
    except ValueError as exc:
        raise SceneError(f"{xml_path} does not compile: {exc}") from exc
    return Scene(directory=directory, meta=meta, model=model, robot=robot)


def _compile_with_robot(scene_xml: str, directory: Path, robot: RobotConfig) -> mujoco.MjModel:
    assets: dict[str, bytes] = {"robot.xml": robot_xml(robot).encode()}
    # from_xml_string resolves relative files against the working directory, so make the
    # directory's files reachable through the asset dictionary as well.
    for path in directory.rglob("*"):
        if path.is_file() and path.suffix.lower() in {".png", ".obj", ".stl", ".msh", ".xml"}:
            rel = path.relative_to(directory).as_posix()
            if rel not in ("scene.xml", "robot.xml"):
                assets[rel] = path.read_bytes()
    return mujoco.MjModel.from_xml_string(scene_xml, assets=assets)
