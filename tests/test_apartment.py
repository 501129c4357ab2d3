"""Procedural apartments: layout rules, determinism, naming contract, walkability, renders."""

from __future__ import annotations

import math
from collections import deque

import mujoco
import numpy as np
import pytest
from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.apartment.preview import box_distance, entry_poses, free_spot, polygon_mask
from clipnav.sim.apartment.rooms import REQUIRED
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.render import CameraRig, RenderConfig
from clipnav.sim.scene import ROOM_TYPES, STRUCTURAL_PREFIXES, Scene, SceneMeta, load_scene
from scipy.ndimage import distance_transform_edt, label

SEEDS = (("A", 0), ("A", 1), ("A", 2), ("A", 3), ("A", 4), ("A", 5), ("B", 0), ("B", 1), ("B", 2))
"""Together these cover every room type, both templates and en-suite bathrooms."""
ROBOT_RADIUS = 0.2
RES = 0.05


@pytest.fixture(scope="module")
def apartments(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Scene]:
    root = tmp_path_factory.mktemp("apartments")
    out = {}
    for style, seed in SEEDS:
        directory = root / f"{style}{seed}"
        generate_apartment(ApartmentConfig(seed=seed, style=style), directory)
        out[(style, seed)] = load_scene(directory)
    return out


def _metas(apartments: dict[tuple[str, int], Scene]) -> list[SceneMeta]:
    return [s.meta for s in apartments.values()]


def test_every_room_type_appears_and_every_scene_compiles(apartments):
    types = {r.type for m in _metas(apartments) for r in m.rooms}
    assert types == set(ROOM_TYPES)
    for (style, seed), scene in apartments.items():
        meta = scene.meta
        assert scene.model.ngeom > 100
        assert meta.name == f"apartment_{style}_{seed:04d}"
        assert (meta.source, meta.style, meta.seed) == ("apartment", style, seed)
        assert 5 <= len(meta.rooms) <= 8
        assert 60.0 <= sum(r.area for r in meta.rooms) <= 120.0
        assert {"living room", "kitchen", "bedroom", "bathroom"} <= {r.type for r in meta.rooms}
        assert (scene.directory / "assets").is_dir()
        assert list((scene.directory / "assets").glob("*.png"))


def test_different_seeds_give_different_layouts(apartments):
    layouts = {tuple(sorted((r.type, r.polygon) for r in m.rooms)) for m in _metas(apartments)}
    assert len(layouts) == len(SEEDS)


def test_same_seed_gives_byte_identical_files(apartments, tmp_path):
    original = apartments[("B", 1)].directory
    generate_apartment(ApartmentConfig(seed=1, style="B"), tmp_path / "again")
    files = sorted(p.relative_to(original) for p in original.rglob("*") if p.is_file())
    again = sorted(
        p.relative_to(tmp_path / "again") for p in (tmp_path / "again").rglob("*") if p.is_file()
    )
    assert files == again
    assert any(f.suffix == ".png" for f in files)
    for rel in files:
        assert (original / rel).read_bytes() == (tmp_path / "again" / rel).read_bytes(), rel


def test_room_polygons_are_ccw_disjoint_and_inside_bounds(apartments):
    for meta in _metas(apartments):
        (x0, y0), (x1, y1) = meta.bounds
        xs = np.arange(x0 + RES / 2, x1, RES)
        ys = np.arange(y0 + RES / 2, y1, RES)
        cover = np.zeros((len(xs), len(ys)), dtype=int)
        for room in meta.rooms:
            poly = room.polygon_array
            x, y = poly[:, 0], poly[:, 1]
            signed = (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2
            assert signed > 0, f"{room.id} is not counter-clockwise"
            assert len(poly) in (4, 6), "rooms are rectangles or L-shapes"
            edges = np.diff(np.vstack([poly, poly[:1]]), axis=0)
            assert np.all((edges[:, 0] == 0) | (edges[:, 1] == 0)), "axis-aligned edges"
            assert poly[:, 0].min() >= x0 and poly[:, 0].max() <= x1
            assert poly[:, 1].min() >= y0 and poly[:, 1].max() <= y1
            cover += polygon_mask(poly, xs, ys)
        assert cover.max() == 1, f"{meta.name}: rooms overlap"
        assert abs(cover.sum() * RES * RES - sum(r.area for r in meta.rooms)) < 0.5


def _door_graph(meta: SceneMeta) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {r.id: set() for r in meta.rooms}
    for d in meta.doors:
        a, b = d.rooms
        assert a in graph and b in graph, f"{d.id} names unknown rooms {d.rooms}"
        graph[a].add(b)
        graph[b].add(a)
    return graph


def test_doors_connect_every_room(apartments):
    for meta in _metas(apartments):
        graph = _door_graph(meta)
        seen, todo = {meta.rooms[0].id}, deque([meta.rooms[0].id])
        while todo:
            for nxt in graph[todo.popleft()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        assert seen == set(graph), f"{meta.name}: unreachable rooms {set(graph) - seen}"
        for d in meta.doors:
            assert 0.9 <= d.width <= 1.1, d
            for rid in d.rooms:
                poly = meta.room(rid).polygon_array
                gap = min(
                    _segment_distance(np.array(d.position), poly[i], poly[(i + 1) % len(poly)])
                    for i in range(len(poly))
                )
                assert gap < 1e-6, f"{d.id} is not on the wall of {rid}"


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - a - t * (b - a)))


def test_ensuite_bathrooms_open_only_into_their_bedroom(apartments):
    ensuites = 0
    for meta in _metas(apartments):
        for room in meta.rooms:
            if room.parent is None:
                continue
            ensuites += 1
            assert room.type == "bathroom"
            assert meta.room(room.parent).type == "bedroom"
            neighbours = _door_graph(meta)[room.id]
            assert neighbours == {room.parent}, f"{room.id} opens into {neighbours}"
    assert ensuites >= 1


def test_rooms_have_their_required_objects_with_colours(apartments):
    for meta in _metas(apartments):
        for room in meta.rooms:
            cats = {o.category for o in meta.objects if o.room_id == room.id}
            missing = set(REQUIRED[room.type]) - cats
            assert not missing, f"{meta.name} {room.name} lacks {missing}"
            if room.type == "bathroom":
                assert cats & {"bathtub", "shower"}
        for o in meta.objects:
            assert o.colors and all(isinstance(c, str) and c.isalpha() for c in o.colors), o
            assert all(s > 0 for s in o.size), o
    kitchens = [r for m in _metas(apartments) for r in m.rooms if r.type == "kitchen"]
    assert kitchens, "no kitchens to check"


def test_geom_names_map_to_ids_and_groups_follow_the_contract(apartments):
    for scene in apartments.values():
        model, meta = scene.model, scene.meta
        ids = {r.id for r in meta.rooms} | {o.id for o in meta.objects} | {d.id for d in meta.doors}
        floors = set()
        for g in range(model.ngeom):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
            assert name, f"geom {g} has no name"
            prefix = scene.label_of_geom(g)
            group = int(model.geom_group[g])
            if prefix == "robot":
                continue
            structural = prefix.startswith(STRUCTURAL_PREFIXES) and prefix.split("_")[1].isdigit()
            assert prefix in ids or structural, f"{name} maps to nothing in scene.json"
            if prefix.startswith("door_"):
                assert prefix in ids, f"{name}: no door {prefix} in scene.json"
            if prefix.startswith("obj_"):
                assert group == 1, name
            elif "/decor" in name:
                assert group == 3 and model.geom_contype[g] == 0, name
            else:
                assert group == 0, name
            if name.endswith("/floor") and prefix.startswith("room_"):
                floors.add(prefix)
        assert floors == {r.id for r in meta.rooms}, "one floor geom per room"
        for o in meta.objects:
            if o.category == "rug":
                assert o.size[2] < 0.02
                rug = [g for g in range(model.ngeom) if scene.label_of_geom(g) == o.id]
                assert rug and all(
                    model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in rug
                )


def _free_space(meta: SceneMeta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells (0.05 m) where the robot's centre may be: inside a room, 0.2 m from walls
    (door openings excepted) and from every object standing on the floor."""
    (x0, y0), (x1, y1) = meta.bounds
    xs, ys = np.arange(x0 + RES / 2, x1, RES), np.arange(y0 + RES / 2, y1, RES)
    px, py = np.meshgrid(xs, ys, indexing="ij")
    inside = np.zeros(px.shape, dtype=bool)
    wall = np.full(px.shape, np.inf)
    for room in meta.rooms:
        poly = room.polygon_array
        inside |= polygon_mask(poly, xs, ys)
        for i in range(len(poly)):
            a, b = poly[i], poly[(i + 1) % len(poly)]
            ab = b - a
            t = np.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / (ab @ ab), 0, 1)
            wall = np.minimum(wall, np.hypot(px - a[0] - t * ab[0], py - a[1] - t * ab[1]))
    blocked = ~inside | (wall < 0.05)
    for d in meta.doors:
        opening = (np.abs(px - d.position[0]) < d.width / 2) & (np.abs(py - d.position[1]) < 0.1)
        opening |= (np.abs(py - d.position[1]) < d.width / 2) & (np.abs(px - d.position[0]) < 0.1)
        blocked &= ~opening
    for o in meta.objects:
        if o.position[2] - o.size[2] / 2 < 0.35 and o.category != "rug":
            blocked |= box_distance(px, py, o.position, o.size, o.yaw) < 1e-9
    free = distance_transform_edt(~blocked) * RES > ROBOT_RADIUS
    return free, px, py


def test_robot_can_reach_every_door_and_object(apartments):
    for meta in _metas(apartments):
        free, px, py = _free_space(meta)
        labels, _ = label(free)
        door_labels = set()
        for d in meta.doors:
            near = np.hypot(px - d.position[0], py - d.position[1]) < 0.06
            door_labels |= set(np.unique(labels[near & free]).tolist())
        assert len(door_labels) == 1 and 0 not in door_labels, f"{meta.name}: doors not connected"
        reach = labels == door_labels.pop()
        for o in meta.objects:
            near = box_distance(px, py, o.position, o.size, o.yaw) < 1.0
            assert (near & reach).any(), f"{meta.name}: cannot approach {o.id} {o.category}"


def _seen(
    scene: Scene, rig: CameraRig, data: mujoco.MjData, pose: Pose2D, room_id: str
) -> tuple[bool, bool, float]:
    """(room floor seen, one of the room's objects seen, fraction of unrendered pixels)."""
    model = scene.model
    adr = [model.joint(f"robot/{j}").qposadr[0] for j in ("x", "y", "yaw")]
    data.qpos[adr] = (pose.x, pose.y, pose.yaw)
    mujoco.mj_forward(model, data)
    views = rig.render(data, segmentation=True)
    seen = {int(g) for g in np.unique(views.segmentation) if g >= 0}
    names = {g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in seen}
    floor = any(n.startswith(f"{room_id}/floor") for n in names.values())
    mine = {o.id for o in scene.meta.objects if o.room_id == room_id}
    obj = bool({scene.label_of_geom(g) for g in seen} & mine) or not mine  # empty hallways
    black = float((views.rgb.max(axis=-1) <= 2).mean())  # the cleared background
    return floor, obj, black


def test_camera_views_see_the_room_floor_an_object_and_no_black_sky(apartments):
    """From inside every room (its most open spot, or just inside one of its doors) the
    segmentation shows the room's floor and one of its objects; no pixel is left unrendered."""
    for key in (("A", 0), ("B", 1)):
        scene = apartments[key]
        meta = scene.meta
        data = mujoco.MjData(scene.model)
        with CameraRig(scene.model, scene.robot, RenderConfig(fast=True)) as rig:
            for room in meta.rooms:
                spot, clearance = free_spot(meta, room)
                assert clearance > ROBOT_RADIUS, f"{room.id}: no room for the robot"
                results = [
                    _seen(scene, rig, data, p, room.id) for p in [spot, *entry_poses(meta, room)]
                ]
                assert any(f and o for f, o, _ in results), f"{meta.name} {room.id}: {results}"
                assert max(b for _, _, b in results) < 0.001, f"{room.id}: pixels see nothing"


def test_windows_show_a_bright_outside_not_black(apartments):
    """Through every window the robot sees the garden/sky backdrop, not the black clear."""
    for key in (("A", 1), ("B", 2)):
        scene = apartments[key]
        model, meta = scene.model, scene.meta
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        adr = [model.joint(f"robot/{j}").qposadr[0] for j in ("x", "y", "yaw")]
        panes = [
            g
            for g in range(model.ngeom)
            if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g).endswith("/pane")
        ]
        assert panes
        bright = 0
        with CameraRig(model, scene.robot, RenderConfig(fast=True)) as rig:
            for g in panes:
                centre = data.geom_xpos[g][:2].copy()
                normal = data.geom_xmat[g].reshape(3, 3)[:2, 2]
                for sign in (1.0, -1.0):
                    p = centre + sign * 1.2 * normal
                    if any(
                        polygon_mask(r.polygon_array, np.array([p[0]]), np.array([p[1]]))[0, 0]
                        for r in meta.rooms
                    ):
                        break
                yaw = math.atan2(centre[1] - p[1], centre[0] - p[0])
                data.qpos[adr] = (p[0], p[1], yaw)
                mujoco.mj_forward(model, data)
                front = rig.render(data).rgb[0]
                h, w = front.shape[:2]
                patch = front[h // 2 - 12 : h // 2 + 12, w // 2 - 12 : w // 2 + 12].max(axis=-1)
                bright += np.median(patch) > 110  # median: a mullion may cross the centre
        assert bright >= 0.8 * len(panes), f"{meta.name}: {bright}/{len(panes)} windows look bright"


def test_bad_config_raises_with_the_valid_choices():
    with pytest.raises(ConfigError, match=r"'C'.*\['A', 'B'\]"):
        ApartmentConfig(style="C")
    with pytest.raises(ConfigError, match="seed"):
        ApartmentConfig(seed=-1)
    with pytest.raises(ConfigError, match="seed"):
        ApartmentConfig(seed=1.5)  # type: ignore[arg-type]


def test_cli_prints_a_summary(tmp_path, capsys):
    from clipnav.sim.apartment.__main__ import main

    assert main(["--seed", "4", "--style", "A", "--out", str(tmp_path / "apt")]) == 0
    out = capsys.readouterr().out
    assert "apartment_A_0004" in out and "rooms" in out
    assert (tmp_path / "apt" / "scene.json").is_file()
