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
from clipnav.sim.output import check_new, os_error
from clipnav.tools.episodes.dataset_schema import (
    REVERIE_RADIUS,
    DatasetError,
    R2REpisodeModel,
    ReveriePathModel,
    check_connectivity,
    check_r2rce,
    check_reverie,
    read_json,
)
from clipnav.tools.episodes.episode import Episode, EpisodeError, Goal, save_episodes

SPLITS = ("val_train_seen", "val_seen", "val_unseen", "train", "test")
__all__ = ["REVERIE_RADIUS", "DatasetError", "import_episodes", "load_connectivity", "read_json"]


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


def load_connectivity(path: Path, scan: str) -> dict[str, Viewpoint]:
    """Viewpoints of ``<scan>_connectivity.json``; ``path`` is that file or its folder."""
    path = Path(path)
    if path.is_dir():
        path = path / f"{scan}_connectivity.json"
    return {
        vp.image_id: Viewpoint(
            vp.image_id, (vp.pose[3], vp.pose[7], vp.pose[11]), vp.height, vp.included
        )
        for vp in check_connectivity(read_json(path), path).root
    }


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


def _reverie_items(data: Any, scan: str, source: Path) -> list[tuple[int, ReveriePathModel]]:
    """The paths of ``scan`` (with their index) in a REVERIE list, checked whole; an
    unknown scan lists the ones present."""
    paths = check_reverie(data, source).root
    items = [(i, p) for i, p in enumerate(paths) if p.scan == scan]
    if not items:
        raise _unknown_scan(scan, {p.scan for p in paths}, source)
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
    for i, item in _reverie_items(data, scan, source):
        base = item.id or f"{item.path_id}_{item.objId}"
        where = f"{source}: path {base!r} ([{i}])"
        unknown = [v for v in item.path if v not in viewpoints]
        if unknown:
            raise DatasetError(
                f"{where}: field path: viewpoints {unknown} are not in the connectivity graph "
                f"of {scan} ({len(viewpoints)} viewpoints)"
            )
        start_vp, goal_vp = viewpoints[item.path[0]], viewpoints[item.path[-1]]
        ref = tuple((viewpoints[v].position[0], viewpoints[v].position[1]) for v in item.path)
        length = polyline_length(np.asarray(ref)) if item.distance is None else item.distance
        start = Pose2D(ref[0][0], ref[0][1], heading_to_yaw(item.heading))
        goal = _reverie_goal(item, house, goal_vp, start_vp.floor_z, where)
        for k, text in enumerate(item.instructions):
            episodes.append(
                _episode(
                    where,
                    id=f"{base}_{k}",
                    scene=scene or scan,
                    split=split,
                    instruction=text.strip(),
                    start=start,
                    goal=goal,
                    reference_path=ref,
                    shortest_path_length=length,
                    extra=(
                        ("dataset", "reverie"),
                        ("heading", str(item.heading)),
                        ("instruction_index", str(k)),
                        ("objId", str(item.objId)),
                        ("path_id", str(item.path_id)),
                        ("scan", scan),
                    ),
                )
            )
    return episodes


def _episode(where: str, **fields: Any) -> Episode:
    """``Episode(**fields)``; a DatasetError naming ``where`` (the file and the item) when
    the dataset's values make no valid episode (an id that cannot name a file...)."""
    try:
        return Episode(**fields)
    except DatasetError:
        raise
    except EpisodeError as exc:
        raise DatasetError(f"{where}: {exc}") from None


def _reverie_goal(
    item: ReveriePathModel, house: House | None, goal_vp: Viewpoint, floor: float, where: str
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
    if item.objId is None:
        raise DatasetError(f"{where}: field objId: is required with --house but missing")
    try:
        obj = house.object(item.objId)
    except HouseError as exc:
        raise DatasetError(f"{where}: objId {item.objId!r}: {exc}") from None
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
    items = check_r2rce(data, source).episodes
    mine = [e for e in items if _scan_of(e.scene_id) == scan]
    if not mine:
        raise _unknown_scan(scan, {_scan_of(e.scene_id) for e in items}, source)
    where = f"{source}: episode"
    return [_r2rce_episode(e, scan, house, split, scene or scan, where) for e in mine]


def _r2rce_episode(
    item: R2REpisodeModel, scan: str, house: House | None, split: str, scene: str, where: str
) -> Episode:
    """One R2R-CE episode of ``scan`` (already checked by its schema)."""
    sx, sy, floor = habitat_to_scene(item.start_position)
    gx, gy, gz = habitat_to_scene(item.goals[0].position)
    ref = tuple(habitat_to_scene(p)[:2] for p in item.reference_path or [item.start_position])
    geodesic = item.info.geodesic_distance if item.info is not None else None
    length = polyline_length(np.asarray(ref)) if geodesic is None else geodesic
    goal = Goal(
        object_id=None,
        category=None,
        room_id=_room_at(house, gx, gy, gz) if house is not None else None,
        position=(gx, gy, round(gz - floor, 4)),
        size=(0.0, 0.0, 0.0),
        yaw=0.0,
        radius=item.goals[0].radius,
        point=(gx, gy),
    )
    return _episode(
        f"{where} {item.episode_id!r}",
        id=str(item.episode_id),
        scene=scene,
        split=split,
        instruction=item.instruction.instruction_text.strip(),
        start=Pose2D(sx, sy, habitat_rotation_to_yaw(item.start_rotation)),
        goal=goal,
        reference_path=ref,
        shortest_path_length=length,
        extra=(
            ("dataset", "r2r-ce"),
            ("scan", scan),
            ("trajectory_id", str(item.trajectory_id)),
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
    force: bool = False,
) -> list[Episode]:
    """Convert one dataset file (exactly one of ``reverie`` / ``r2rce``) and write ``out``.

    ``connectivity`` (file or folder) is needed for REVERIE; ``house`` gives REVERIE its
    target objects and R2R-CE goals their room. ``scene`` names the scene in the episodes
    (default: the scan id). An existing ``out`` is replaced only with ``force``, and then
    whole; every input is read and checked before the file is written, whole or not at all.
    """
    if reverie is not None and r2rce is not None:
        raise DatasetError("give one dataset file: a REVERIE file or an R2R-CE file, not both")
    out = Path(out)
    if out.is_dir():
        raise DatasetError(f"--out {out} is a directory; give the episodes file, FILE.json")
    _check_not_an_input(out, [reverie, r2rce, house, connectivity])
    check_new(out, force=force)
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
    _write(out, scene or scan, episodes)
    return episodes


def _check_not_an_input(out: Path, inputs: list[Path | None]) -> None:
    """DatasetError when ``out`` is one of the input files or inside an input folder."""
    target = out.resolve()
    for given in inputs:
        if given is not None and (
            target == Path(given).resolve() or Path(given).resolve() in target.parents
        ):
            raise DatasetError(
                f"--out {out} is the input {given}; inputs are only read, so write elsewhere"
            )


def _write(out: Path, scene: str, episodes: list[Episode]) -> None:
    """``out`` written whole (beside it, then renamed); folders made for it are removed
    again when the write fails."""
    made = [p for p in out.parents if not p.exists()]
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise os_error(out.parent, exc) from None
    try:
        save_episodes(out, scene, episodes)
    except BaseException:
        for p in made:  # deepest first
            p.rmdir()
        raise
