"""Occupancy, geodesics, paths, errors and the cache of sim/navmap.py on tiny inline scenes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.errors import ConfigError, NavMapError
from clipnav.sim.navmap import NavMap, NavMapConfig, model_fingerprint
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, SceneMeta, load_scene, write_scene_dir

DOOR = (0.3, 1.2)
"""y span of the door opening in the wall x in [-0.05, 0.05] of the two-room house, m."""


def box(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> str:
    """An axis-aligned box geom from corner ``lo`` to corner ``hi`` (metres)."""
    size = " ".join(f"{(b - a) / 2:.4f}" for a, b in zip(lo, hi, strict=True))
    pos = " ".join(f"{(a + b) / 2:.4f}" for a, b in zip(lo, hi, strict=True))
    return f'<geom name="{name}" type="box" size="{size}" pos="{pos}"/>'


def make_scene(directory: Path, body: str, robot: RobotConfig | None = None) -> Scene:
    robot = robot or RobotConfig()
    xml = f'<mujoco><include file="robot.xml"/><worldbody>{body}</worldbody></mujoco>'
    meta = SceneMeta(name=directory.name, source="apartment", bounds=((-4, -2), (4, 2)))
    write_scene_dir(directory, xml, meta, robot)
    return load_scene(directory, robot)


def room_walls(x0: float, y0: float, x1: float, y1: float) -> str:
    """Four 0.1 m thick, 2.5 m high walls outside the interior [x0, x1] x [y0, y1]."""
    t, h = 0.1, 2.5
    return "".join(
        [
            box("wall_1/a", (x0 - t, y0 - t, 0), (x0, y1 + t, h)),
            box("wall_2/a", (x1, y0 - t, 0), (x1 + t, y1 + t, h)),
            box("wall_3/a", (x0, y0 - t, 0), (x1, y0, h)),
            box("wall_4/a", (x0, y1, 0), (x1, y1 + t, h)),
            box("room_1/floor", (x0 - t, y0 - t, -0.02), (x1 + t, y1 + t, 0)),
            box("room_1/ceiling", (x0 - t, y0 - t, 2.5), (x1 + t, y1 + t, 2.55)),
        ]
    )


def house_body(box_x: float = 2.5) -> str:
    """Two 4 x 3 m rooms (x < 0 and x > 0) joined by a door in y in DOOR; a table,
    a rug, a ceiling lamp, a box and a closed closet (an unreachable pocket)."""
    legs = "".join(
        f'<geom name="obj_table/leg{i}" type="cylinder" size="0.025 0.365" '
        f'pos="{-2 + sx * 0.45} {0.5 + sy * 0.25} 0.365"/>'
        for i, (sx, sy) in enumerate([(-1, -1), (-1, 1), (1, -1), (1, 1)])
    )
    closet = [((3.05, -1.45), (3.95, -1.4)), ((3.05, -0.6), (3.95, -0.55)),
              ((3.05, -1.4), (3.1, -0.6)), ((3.9, -1.4), (3.95, -0.6))]  # fmt: skip
    return "".join(
        [
            room_walls(-4.0, -1.5, 4.0, 1.5),
            box("wall_5/lower", (-0.05, -1.5, 0), (0.05, DOOR[0], 2.5)),
            box("wall_5/upper", (-0.05, DOOR[1], 0), (0.05, 1.5, 2.5)),
            box("obj_table/top", (-2.5, 0.2, 0.73), (-1.5, 0.8, 0.77)),
            legs,
            box("obj_rug/rug", (1.0, -1.0, 0), (2.0, -0.4, 0.01)),
            '<geom name="obj_lamp/shade" type="cylinder" size="0.2 0.35" pos="-2.5 -0.5 2.15"/>',
            box("obj_box/box", (box_x - 0.2, 0.6, 0), (box_x + 0.2, 1.0, 0.4)),
            *(
                box(f"wall_6/{i}", (a[0], a[1], 0), (b[0], b[1], 2.5))
                for i, (a, b) in enumerate(closet)
            ),  # fmt: skip
        ]
    )


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return make_scene(tmp_path_factory.mktemp("house"), house_body())


@pytest.fixture(scope="module")
def house_map(house: Scene) -> NavMap:
    return NavMap.from_model(house.model)


def occupied(nav: NavMap, xy: tuple[float, float]) -> bool:
    r, c = nav.world_to_cell(np.asarray(xy))
    return bool(nav.occupancy[r, c])


def test_config_is_validated() -> None:
    with pytest.raises(ConfigError, match="resolution"):
        NavMapConfig(resolution=0.0)
    with pytest.raises(ConfigError, match="band low must be below band high"):
        NavMapConfig(band=(1.0, 0.5))
    with pytest.raises(ConfigError, match="robot_radius"):
        NavMapConfig(robot_radius=-0.1)


def test_occupancy_of_walls_furniture_rug_and_lamp(house_map: NavMap) -> None:
    nav = house_map
    assert occupied(nav, (0.0, -1.0)) and not nav.is_free((0.0, -1.0))  # dividing wall
    assert occupied(nav, (-4.05, 0.0))  # outer wall
    assert nav.is_free((-3.0, -0.8)) and nav.is_free((2.0, 0.0))  # room middles
    assert occupied(nav, (-2.0, 0.5)) and not nav.is_free((-2.0, 0.5))  # under the table top
    assert occupied(nav, (-2.45, 0.25))  # a table leg
    assert not nav.is_free((2.5, 0.5)) and nav.is_free((2.5, 0.3))  # box: 0.1 m, 0.3 m away
    assert not occupied(nav, (1.5, -0.7)) and nav.is_free((1.5, -0.7))  # the rug
    assert not occupied(nav, (-2.5, -0.5)) and nav.is_free((-2.5, -0.5))  # under the lamp
    assert nav.is_free((0.0, 0.75))  # the middle of the door
    assert nav.unreachable[tuple(nav.world_to_cell(np.array([3.5, -1.0])))]  # closet


def test_free_area_of_a_room_matches_hand_computation(tmp_path: Path) -> None:
    # 4 x 3 m interior, robot radius 0.2: the disc's centre stays in a 3.6 x 2.6 m box.
    scene = make_scene(tmp_path / "room", room_walls(-2.0, -1.5, 2.0, 1.5))
    nav = NavMap.from_model(scene.model)
    assert nav.area_m2 == pytest.approx(3.6 * 2.6, rel=0.01)
    assert not nav.unreachable.any()
    # A 1.0 x 0.6 m box in the middle removes its footprint grown by 0.2 m with rounded
    # corners: 1.4 * 1.0 - (4 - pi) * 0.2**2 = 1.366 m^2.
    table = box("obj_t/top", (-0.5, -0.3, 0.0), (0.5, 0.3, 0.75))
    scene = make_scene(tmp_path / "table", room_walls(-2.0, -1.5, 2.0, 1.5) + table)
    with_table = NavMap.from_model(scene.model)
    removed = nav.area_m2 - with_table.area_m2
    assert removed == pytest.approx(1.4 * 1.0 - (4 - math.pi) * 0.04, abs=0.04)


def test_visual_only_mesh_wall_triangles_block(tmp_path: Path) -> None:
    # A vertical two-triangle quad across the room (no thickness, no collision) splits it.
    quad = '<geom name="wall_9/scan" type="mesh" mesh="quad" contype="0" conaffinity="0"/>'
    asset = (
        '<asset><mesh name="quad" vertex="0.5 -1.5 0  0.5 1.5 0  0.5 1.5 2.5  0.5 -1.5 2.5" '
        'face="0 1 2  0 2 3" inertia="shell"/></asset>'
    )
    xml = (
        f'<mujoco><include file="robot.xml"/>{asset}<worldbody>'
        f"{room_walls(-2.0, -1.5, 2.0, 1.5)}{quad}</worldbody></mujoco>"
    )
    meta = SceneMeta(name="mesh", source="import", bounds=((-2, -1.5), (2, 1.5)))
    write_scene_dir(tmp_path / "mesh", xml, meta)
    nav = NavMap.from_model(load_scene(tmp_path / "mesh").model)
    assert occupied(nav, (0.5, 0.0)) and not nav.is_free((0.6, 0.0))
    assert nav.is_free((-1.0, 0.0)) and not nav.is_free((1.2, 0.0))  # right part: smaller
    assert nav.unreachable[tuple(nav.world_to_cell(np.array([1.2, 0.0])))]
    assert nav.area_m2 == pytest.approx((2.5 - 0.4) * 2.6, rel=0.01)


def crossings_of_wall(path: np.ndarray) -> list[float]:
    """y where each path segment crosses the plane x = 0."""
    ys = []
    for (x0, y0), (x1, y1) in zip(path[:-1], path[1:], strict=True):
        if (x0 < 0) != (x1 < 0):
            ys.append(y0 + (y1 - y0) * (0 - x0) / (x1 - x0))
    return ys


def dense(path: np.ndarray, step: float = 0.01) -> np.ndarray:
    pts = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(2, int(np.linalg.norm(b - a) / step) + 1)
        pts.extend(a + t * (b - a) for t in np.linspace(0, 1, n)[1:])
    return np.array(pts)


@pytest.mark.parametrize("simplify", [True, False])
def test_paths_between_rooms_go_through_the_door(house_map: NavMap, simplify: bool) -> None:
    rng = np.random.default_rng(0)
    pts = house_map.free_points()
    left, right = pts[pts[:, 0] < -0.3], pts[pts[:, 0] > 0.3]
    for _ in range(8):
        a = left[rng.integers(len(left))]
        b = right[rng.integers(len(right))]
        path = house_map.shortest_path(a, b, simplify=simplify)
        np.testing.assert_array_equal(path[0], a)
        np.testing.assert_array_equal(path[-1], b)
        assert all(house_map.is_free(p) for p in dense(path))
        ys = crossings_of_wall(path)
        assert len(ys) == 1 and DOOR[0] + 0.2 <= ys[0] <= DOOR[1] - 0.2
        if simplify:
            assert len(path) <= 8


def test_geodesic_against_euclidean_and_hand_values(house_map: NavMap) -> None:
    nav = house_map
    # In the open: the straight line.
    assert nav.geodesic((-3.5, -1.0), (-1.0, -1.2)) == pytest.approx(math.hypot(2.5, 0.2))
    # Around the door jamb: tangent to the 0.2 m circles about the jamb's corners
    # (-0.05, 0.3) and (0.05, 0.3), along the arcs, and the 0.1 m flat between them.
    a, corner, r = np.array([-2.0, -1.0]), np.array([-0.05, 0.3]), 0.2
    d = np.linalg.norm(a - corner)
    tangent = math.sqrt(d**2 - r**2)
    to_a = math.atan2(*(a - corner)[::-1])  # direction from the corner to a
    touch = to_a - math.acos(r / d) + 2 * math.pi  # the tangent point's angle (upper left)
    arc = r * (touch - math.pi / 2)
    hand = 2 * (tangent + arc) + 0.1
    assert nav.geodesic(a, (2.0, -1.0)) == pytest.approx(hand, abs=0.05)
    rng = np.random.default_rng(1)
    pts = nav.free_points()
    for _ in range(10):
        p, q = pts[rng.integers(len(pts), size=2)]
        assert nav.geodesic(p, q) >= np.linalg.norm(p - q) - 1e-9


def test_distance_field(house_map: NavMap) -> None:
    nav = house_map
    goal = nav.cell_to_world(nav.world_to_cell(np.array([2.0, -1.0])))
    field = nav.distance_field(goal)
    assert field.shape == nav.shape
    assert field[tuple(nav.world_to_cell(goal))] == 0.0
    assert math.isinf(field[tuple(nav.world_to_cell(np.array([0.0, -1.0])))])  # wall
    assert math.isinf(field[tuple(nav.world_to_cell(np.array([3.5, -1.0])))])  # closet
    along_axis = goal - [1.0, 0.0]
    assert field[tuple(nav.world_to_cell(along_axis))] == pytest.approx(1.0)
    start = nav.cell_to_world(nav.world_to_cell(np.array([-2.0, -1.0])))
    grid = field[tuple(nav.world_to_cell(start))]
    geo = nav.geodesic(start, goal)
    assert geo <= grid <= geo * 1.083  # the 8-connected metric is at most 8.2 % long
    assert np.isfinite(field).sum() == nav.navigable.sum()


def test_bad_points_raise_clear_errors(house_map: NavMap) -> None:
    nav = house_map
    with pytest.raises(NavMapError) as err:
        nav.geodesic((9.0, 0.0), (2.0, 0.0))
    msg = str(err.value)
    assert type(err.value) is NavMapError
    for piece in ("start (9.000, 0.000) is outside the map", "map bounds x [", "nearest free"):
        assert piece in msg
    with pytest.raises(NavMapError, match=r"goal \(-2.000, 0.500\) is inside an obstacle"):
        nav.shortest_path((2.0, 0.0), (-2.0, 0.5))
    with pytest.raises(NavMapError, match=r"nearest free point: \(-?\d"):
        nav.shortest_path((2.0, 0.0), (-2.0, 0.5))
    with pytest.raises(NavMapError, match=r"goal \(3.500, -1.000\) is unreachable"):
        nav.geodesic((2.0, 0.0), (3.5, -1.0))
    with pytest.raises(NavMapError, match="finite"):
        nav.geodesic((np.nan, 0.0), (2.0, 0.0))
    near = nav.nearest_free((-2.0, 0.5))
    assert nav.is_free(near) and np.linalg.norm(near - [-2.0, 0.5]) < 0.6
    with pytest.raises(NavMapError, match="max_distance"):
        nav.nearest_free((-2.0, 0.5), max_distance=0.1)


def test_cells_and_line_of_sight(house_map: NavMap) -> None:
    nav = house_map
    p = np.array([-1.23, 0.456])
    centre = nav.cell_to_world(nav.world_to_cell(p))
    assert np.all(np.abs(centre - p) <= nav.resolution / 2 + 1e-12)
    assert nav.grid_line_of_sight((-3.0, -1.0), (-1.0, -1.0))
    assert not nav.grid_line_of_sight((-1.0, -1.0), (1.0, -1.0))  # through the wall
    assert nav.free_points().shape == (int(nav.navigable.sum()), 2)
    x0, x1, y0, y1 = nav.extent
    assert (x1 - x0, y1 - y0) == pytest.approx(
        (nav.shape[1] * nav.resolution, nav.shape[0] * nav.resolution)
    )


def test_save_load_round_trip_and_stale_cache(
    house: Scene, house_map: NavMap, tmp_path: Path
) -> None:
    path = tmp_path / "navmap.npz"
    house_map.save(path)
    loaded = NavMap.load(path, model=house.model)
    np.testing.assert_array_equal(loaded.occupancy, house_map.occupancy)
    np.testing.assert_array_equal(loaded.navigable, house_map.navigable)
    np.testing.assert_array_equal(loaded.origin, house_map.origin)
    assert loaded.config == house_map.config and loaded.fingerprint == house_map.fingerprint
    assert loaded.geodesic((-2, -1), (2, -1)) == house_map.geodesic((-2, -1), (2, -1))
    # The robot is not part of the fingerprint; scene geometry and config are.
    other_robot = make_scene(tmp_path / "robot", house_body(), RobotConfig(camera_height=1.0))
    assert model_fingerprint(other_robot.model, house_map.config) == house_map.fingerprint
    moved = make_scene(tmp_path / "moved", house_body(box_x=2.6))
    with pytest.raises(NavMapError, match="stale navmap cache"):
        NavMap.load(path, model=moved.model)
    with pytest.raises(NavMapError, match="stale navmap cache"):
        NavMap.load(path, model=house.model, config=NavMapConfig(robot_radius=0.25))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(NavMapError, match="is not a navmap cache"):
        NavMap.load(tmp_path / "junk.npz")
