"""REVERIE and R2R-CE (VLN-CE) episodes -> clipnav ``episodes.json`` for an imported scan.

Needs no mesh: episodes can be prepared before the scan is converted, then run with
``clipnav eval --scene DIR --episodes-file FILE``. x and y are the Matterport (``.house``,
connectivity) frame, which the importer keeps; z is relative to the floor under the
start (the importer puts the imported level's floor at z = 0).

REVERIE: one episode per instruction, id ``<path id>_<objId>_<k>``; start = the first
viewpoint of the path, yaw from the Matterport heading (0 = +y, clockwise), i.e.
``yaw = pi/2 - heading``; goal = the ``.house`` object ``objId`` when ``--house`` is
given (structural objects fall back to the last viewpoint), else the last viewpoint;
success radius 3 m. Floor height at a viewpoint = pose z - camera height.

R2R-CE: habitat is Y up, ``(x, y, z)_habitat = (x, z, -y)_mp3d``, so
``(x, y, z)_mp3d = (x_h, -z_h, y_h)``; the start yaw is the heading of the agent's
forward axis (habitat -Z) turned by ``start_rotation`` (x, y, z, w); for a turn by theta
about +Y, ``yaw = theta + pi/2``. Goal = ``goals[0]`` (point goal, its radius).
The two conventions agree on the public val_seen data: R2R-CE start rotations are the
R2R headings rounded to 30 degrees.
"""

from __future__ import annotations

import gzip
import json
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.sim.geometry import Pose2D, polyline_length, wrap_angle
from clipnav.sim.importer.house import House, HouseError, object_id, room_id
from clipnav.sim.importer.house_parser import load_house
from clipnav.tools.episodes.episode import Episode, EpisodeError, Goal, save_episodes

REVERIE_RADIUS = 3.0
"""Metres: REVERIE success (the target is visible within 3 m)."""
SPLITS = ("val_train_seen", "val_seen", "val_unseen", "train", "test")


class DatasetError(EpisodeError):
    """A dataset file is missing, malformed, or does not hold the requested scan."""


@dataclass(frozen=True)
class Viewpoint:
    """A connectivity panorama: camera position (x, y, z) metres and camera height."""

    id: str
    position: tuple[float, float, float]
    height: float
    included: bool

    @property
    def floor_z(self) -> float:
        """Floor height under the camera: pose z - height, metres."""
        return self.position[2] - self.height


def heading_to_yaw(heading: float) -> float:
    """Matterport heading (radians, 0 = +y, clockwise) -> clipnav yaw (CCW from +x)."""
    return wrap_angle(math.pi / 2.0 - heading)


def habitat_to_scene(p: Sequence[float]) -> tuple[float, float, float]:
    """Habitat (x, y, z), Y up -> Matterport / scene (x, -z, y), Z up, metres."""
    return (float(p[0]), -float(p[2]), float(p[1]))


def habitat_rotation_to_yaw(q: Sequence[float]) -> float:
    """Yaw of the agent's forward axis (habitat -Z) rotated by quaternion (x, y, z, w).

    ``f = v + 2 w (u x v) + 2 u x (u x v)`` with u = (x, y, z), v = (0, 0, -1); in the
    scene frame f is ``(f_x, -f_z)``, so ``yaw = atan2(-f_z, f_x)``. For a rotation by theta
    about +Y this is ``theta + pi/2``.
    """
    x, y, z, w = (float(c) for c in q)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or norm < 1e-9:
        raise DatasetError(f"start_rotation {list(q)} is not a rotation quaternion (x, y, z, w)")
    u = np.array([x, y, z]) / norm
    v = np.array([0.0, 0.0, -1.0])
    t = np.cross(u, v)
    f = v + 2.0 * (w / norm) * t + 2.0 * np.cross(u, t)
    return wrap_angle(math.atan2(-float(f[2]), float(f[0])))


def read_json(path: Path) -> Any:
    """JSON from ``path`` (gzip when it ends in ``.gz``)."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"no file at {path}")
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt", encoding="utf-8") as fh:
                return json.load(fh)
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path} is not valid JSON: {exc}") from exc


def load_connectivity(path: Path, scan: str) -> dict[str, Viewpoint]:
    """Viewpoints of ``<scan>_connectivity.json``; ``path`` is that file or its folder."""
    path = Path(path)
    if path.is_dir():
        path = path / f"{scan}_connectivity.json"
    data = read_json(path)
    if not isinstance(data, list):
        raise DatasetError(f"{path}: a connectivity file is a list of viewpoints")
    out = {}
    for i, entry in enumerate(data):
        try:
            pose = [float(v) for v in entry["pose"]]
            if len(pose) != 16:
                raise ValueError(f"pose has {len(pose)} values, expected 16")
            out[str(entry["image_id"])] = Viewpoint(
                id=str(entry["image_id"]),
                position=(pose[3], pose[7], pose[11]),
                height=float(entry["height"]),
                included=bool(entry.get("included", True)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"{path}: viewpoint {i} is missing or has a bad {exc}") from exc
    return out


def _split_of(path: Path, split: str | None) -> str:
    if split:
        return split
    for name in SPLITS:
        if re.search(rf"(^|[_/.-]){name}([_/.-]|$)", path.name):
            return name
    return "all"


def _unknown_scan(scan: str, present: set[str], path: Path) -> DatasetError:
    return DatasetError(
        f"no episodes of scan {scan!r} in {path}; scans present: {', '.join(sorted(present))}"
    )


def _field(entry: dict[str, Any], key: str, where: str) -> Any:
    if not isinstance(entry, dict) or key not in entry:
        raise DatasetError(f"{where} has no field {key!r}")
    return entry[key]


def _reverie_items(data: Any, scan: str, source: Path) -> list[dict[str, Any]]:
    """The paths of ``scan`` in a REVERIE list; an unknown scan lists the ones present."""
    if not isinstance(data, list):
        raise DatasetError(f"{source}: a REVERIE file is a list of paths")
    items = [e for e in data if isinstance(e, dict) and e.get("scan") == scan]
    if not items:
        raise _unknown_scan(scan, {str(e.get("scan")) for e in data if isinstance(e, dict)}, source)
    return items


def reverie_episodes(
    data: Any,
    scan: str,
    viewpoints: dict[str, Viewpoint],
    *,
    house: House | None = None,
    split: str = "all",
    scene: str | None = None,
    source: Path = Path("REVERIE.json"),
) -> list[Episode]:
    """Episodes of ``scan`` from a REVERIE list (module docstring)."""
    episodes = []
    for item in _reverie_items(data, scan, source):
        where = f"{source}: path {item.get('id', item.get('path_id', '?'))!r}"
        path = [str(v) for v in _field(item, "path", where)]
        unknown = [v for v in path if v not in viewpoints]
        if unknown or not path:
            raise DatasetError(
                f"{where}: viewpoints {unknown or path} are not in the connectivity graph "
                f"of {scan} ({len(viewpoints)} viewpoints)"
            )
        start_vp, goal_vp = viewpoints[path[0]], viewpoints[path[-1]]
        floor = start_vp.floor_z
        ref = tuple((viewpoints[v].position[0], viewpoints[v].position[1]) for v in path)
        try:
            yaw = heading_to_yaw(float(_field(item, "heading", where)))
            length = float(item.get("distance", polyline_length(np.asarray(ref))))
        except (TypeError, ValueError) as exc:
            raise DatasetError(f"{where}: bad heading or distance: {exc}") from exc
        start = Pose2D(ref[0][0], ref[0][1], yaw)
        goal = _reverie_goal(item, house, goal_vp, floor, where)
        instructions = _field(item, "instructions", where)
        if not isinstance(instructions, list) or not instructions:
            raise DatasetError(f"{where}: 'instructions' must be a non-empty list")
        base = str(item.get("id", f"{item.get('path_id')}_{item.get('objId')}"))
        for k, text in enumerate(instructions):
            episodes.append(
                Episode(
                    id=f"{base}_{k}",
                    scene=scene or scan,
                    split=split,
                    instruction=str(text).strip(),
                    start=start,
                    goal=goal,
                    reference_path=ref,
                    shortest_path_length=length,
                    extra=(
                        ("dataset", "reverie"),
                        ("heading", str(item["heading"])),
                        ("instruction_index", str(k)),
                        ("objId", str(item.get("objId"))),
                        ("path_id", str(item.get("path_id"))),
                        ("scan", scan),
                    ),
                )
            )
    return episodes


def _reverie_goal(
    item: dict[str, Any], house: House | None, goal_vp: Viewpoint, floor: float, where: str
) -> Goal:
    point = (goal_vp.position[0], goal_vp.position[1])
    fallback = Goal(
        object_id=None,
        category=None,
        room_id=None,
        position=(point[0], point[1], round(goal_vp.floor_z - floor, 4)),
        size=(0.0, 0.0, 0.0),
        yaw=0.0,
        radius=REVERIE_RADIUS,
        point=point,
    )
    if house is None:
        return fallback
    try:
        obj = house.object(int(_field(item, "objId", where)))
    except (HouseError, TypeError, ValueError) as exc:
        raise DatasetError(f"{where}: objId {item.get('objId')!r}: {exc}") from exc
    if house.is_structural(obj):
        warnings.warn(
            f"{where}: target objId {obj.index} is a {house.category_name(obj)} (structure, not "
            "in scene.json); the goal is the last viewpoint",
            stacklevel=4,
        )
        return fallback
    (x, y, z), size, yaw = obj.gravity_box()
    return Goal(
        object_id=object_id(obj.index),
        category=house.category_name(obj),
        room_id=room_id(obj.region_index) if obj.region_index >= 0 else None,
        position=(round(x, 4), round(y, 4), round(z - floor, 4)),
        size=(round(size[0], 4), round(size[1], 4), round(size[2], 4)),
        yaw=round(yaw, 6),
        radius=REVERIE_RADIUS,
        point=point,
    )


def _scan_of(scene_id: str) -> str:
    """``mp3d/<scan>/<scan>.glb`` or an HM3D ``.../<id>.basis.glb`` -> the scan id."""
    return Path(scene_id).name.split(".")[0]


def r2rce_episodes(
    data: Any,
    scan: str,
    *,
    house: House | None = None,
    split: str = "all",
    scene: str | None = None,
    source: Path = Path("R2R_VLNCE.json.gz"),
) -> list[Episode]:
    """Episodes of ``scan`` from an R2R-CE ``{"episodes": [...]}`` file (module docstring)."""
    items = _field(data, "episodes", str(source))
    if not isinstance(items, list):
        raise DatasetError(f"{source}: 'episodes' must be a list")
    present = {_scan_of(str(e.get("scene_id", "?"))) for e in items if isinstance(e, dict)}
    mine = [e for e in items if isinstance(e, dict) and _scan_of(str(e.get("scene_id"))) == scan]
    if not mine:
        raise _unknown_scan(scan, present, source)
    return [_r2rce_episode(item, scan, house, split, scene or scan, source) for item in mine]


def _r2rce_episode(
    item: dict[str, Any], scan: str, house: House | None, split: str, scene: str, source: Path
) -> Episode:
    """One R2R-CE episode of ``scan`` (DatasetError names it when malformed)."""
    where = f"{source}: episode {item.get('episode_id', '?')!r}"
    try:
        start_h = [float(v) for v in _field(item, "start_position", where)]
        sx, sy, floor = habitat_to_scene(start_h)
        yaw = habitat_rotation_to_yaw(_field(item, "start_rotation", where))
        goals = _field(item, "goals", where)
        gx, gy, gz = habitat_to_scene([float(v) for v in _field(goals[0], "position", where)])
        radius = float(goals[0].get("radius", REVERIE_RADIUS))
        ref = tuple(habitat_to_scene(p)[:2] for p in item.get("reference_path") or [start_h])
        text = str(_field(_field(item, "instruction", where), "instruction_text", where))
        length = float(
            (item.get("info") or {}).get("geodesic_distance", polyline_length(np.asarray(ref)))
        )
    except (TypeError, ValueError, IndexError) as exc:
        raise DatasetError(f"{where} is malformed: {exc}") from exc
    goal = Goal(
        object_id=None,
        category=None,
        room_id=_room_at(house, gx, gy, gz) if house is not None else None,
        position=(gx, gy, round(gz - floor, 4)),
        size=(0.0, 0.0, 0.0),
        yaw=0.0,
        radius=radius,
        point=(gx, gy),
    )
    return Episode(
        id=str(item.get("episode_id")),
        scene=scene,
        split=split,
        instruction=text.strip(),
        start=Pose2D(sx, sy, yaw),
        goal=goal,
        reference_path=ref,
        shortest_path_length=length,
        extra=(
            ("dataset", "r2r-ce"),
            ("scan", scan),
            ("trajectory_id", str(item.get("trajectory_id"))),
        ),
    )


def _room_at(house: House, x: float, y: float, z: float) -> str | None:
    """The smallest region whose box holds the floor point (x, y, z), else None."""
    best: tuple[float, str] | None = None
    for r in house.regions:
        (x0, y0, z0), (x1, y1, z1) = r.bbox
        if x0 <= x <= x1 and y0 <= y <= y1 and z0 - 0.5 <= z <= z1:
            area = (x1 - x0) * (y1 - y0)
            if best is None or area < best[0]:
                best = (area, room_id(r.index))
    return best[1] if best else None


def import_episodes(
    *,
    scan: str,
    out: Path,
    reverie: Path | None = None,
    r2rce: Path | None = None,
    connectivity: Path | None = None,
    house: Path | None = None,
    split: str | None = None,
    scene: str | None = None,
) -> list[Episode]:
    """Convert one dataset file (exactly one of ``reverie`` / ``r2rce``) and write ``out``.

    ``connectivity`` (file or folder) is needed for REVERIE; ``house`` gives REVERIE its
    target objects and R2R-CE goals their room. ``scene`` names the scene in the episodes
    (default: the scan id). The file is written whole or not at all.
    """
    if reverie is not None and r2rce is not None:
        raise DatasetError("give one dataset file: a REVERIE file or an R2R-CE file, not both")
    parsed = load_house(house) if house is not None else None
    if reverie is not None:
        if connectivity is None:
            raise DatasetError(
                "REVERIE positions come from the connectivity graph: pass --connectivity DIR "
                f"(the folder with {scan}_connectivity.json)"
            )
        data = read_json(reverie)
        _reverie_items(data, scan, reverie)  # an unknown scan fails before the graph is read
        episodes = reverie_episodes(
            data,
            scan,
            load_connectivity(connectivity, scan),
            house=parsed,
            split=_split_of(reverie, split),
            scene=scene,
            source=reverie,
        )
    elif r2rce is not None:
        episodes = r2rce_episodes(
            read_json(r2rce),
            scan,
            house=parsed,
            split=_split_of(r2rce, split),
            scene=scene,
            source=r2rce,
        )
    else:
        raise DatasetError("give a dataset file: a REVERIE file or an R2R-CE file")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    save_episodes(tmp, scene or scan, episodes)
    tmp.replace(out)
    return episodes
