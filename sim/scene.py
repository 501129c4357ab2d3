"""Scene directories: ``scene.xml`` + ``robot.xml`` + ``scene.json`` + ``assets/``.

A scene directory is what every producer (apartment generator, scan importer) writes and
what the simulator loads. ``scene.json`` carries the semantics (rooms, objects, doors);
geom names carry the ids (``obj_17/frame`` belongs to object ``obj_17``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from clipnav.sim.errors import SceneError
from clipnav.sim.robot import RobotConfig, robot_xml
from clipnav.sim.scene_schema import SCENE_FORMAT, SCENE_VERSION, check_scene_json
from clipnav.sim.schema import read_json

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
    def from_json(cls, data: Any, source: str = "scene.json") -> SceneMeta:
        """The metadata of a parsed scene.json, checked strictly (:mod:`sim.scene_schema`);
        SceneError names ``source``, the item and the field."""
        m = check_scene_json(data, source)
        return cls(
            name=m.name,
            source=m.source,
            bounds=((m.bounds[0][0], m.bounds[0][1]), (m.bounds[1][0], m.bounds[1][1])),
            rooms=tuple(
                Room(
                    id=r.id,
                    type=r.type,
                    name=r.name,
                    polygon=tuple((float(x), float(y)) for x, y in r.polygon),
                    floor_height=float(r.floor_height),
                    parent=r.parent,
                )
                for r in m.rooms
            ),
            objects=tuple(
                SceneObject(
                    id=o.id,
                    category=o.category,
                    room_id=o.room_id,
                    position=(float(o.position[0]), float(o.position[1]), float(o.position[2])),
                    size=(float(o.size[0]), float(o.size[1]), float(o.size[2])),
                    yaw=float(o.yaw),
                    colors=tuple(o.colors),
                )
                for o in m.objects
            ),
            doors=tuple(
                Door(
                    id=d.id,
                    rooms=(d.rooms[0], d.rooms[1]),
                    position=(float(d.position[0]), float(d.position[1])),
                    width=float(d.width),
                )
                for d in m.doors
            ),
            style=m.style,
            seed=m.seed,
            geometry_only=m.geometry_only,
            up_axis=m.up_axis,
            units=m.units,
            extra=dict(m.extra),
        )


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
    data = json.loads(json.dumps(meta.to_json()))
    SceneMeta.from_json(data, str(directory / "scene.json"))  # what load_meta will check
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
    return SceneMeta.from_json(read_json(path, SceneError, "scene.json"), str(path))


FINGERPRINTED: tuple[str, ...] = ("scene.json", "scene.xml")
"""A scene's own files (with everything under ``assets/``); not robot.xml (the robot is
substituted at load), the navmap cache or episodes."""


def scene_fingerprint(directory: Path | str) -> str:
    """sha256 hex over the scene's files (:data:`FINGERPRINTED` and ``assets/``): each
    relative path and its bytes' sha256, in sorted order. What a results record stores to
    tell whether a resumed episode's scene is still the same."""
    directory = Path(directory)
    files = [directory / name for name in FINGERPRINTED]
    assets = directory / "assets"
    if assets.is_dir():
        files += sorted(p for p in assets.rglob("*") if p.is_file())
    total = hashlib.sha256()
    for path in files:
        digest = hashlib.sha256()
        try:
            with open(path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    digest.update(block)
        except OSError as exc:
            raise SceneError(f"cannot read {path}: {exc.strerror or exc}") from None
        total.update(path.relative_to(directory).as_posix().encode() + b"\0")
        total.update(digest.digest())
    return total.hexdigest()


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
