"""Depth back-projection, view footprints and the value map, against a hand-placed bed."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from clipnav.navigator.mapping.coverage import ExploredMap, footprints, view_confidence
from clipnav.navigator.mapping.projection import CameraModel, back_project
from clipnav.navigator.mapping.value_grid import ValueMap
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene

from tests.scenes import write_house

ROBOT = RobotConfig(width=64, height=64, depth=True)
POSE = Pose2D(4.9, 2.0, 0.0)  # in the bedroom, facing the bed (x in [6.1, 7.9])
CAMERA = CameraModel(height=ROBOT.camera_height)


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    d = write_house(tmp_path_factory.mktemp("vm") / "house")
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        e.reset(options={"pose": POSE})
        yield e


def test_back_projection_puts_the_image_centre_on_the_bed_face(env: NavEnv) -> None:
    obs = env.teleport(POSE)
    assert obs.views.depth is not None
    pts = back_project(obs.views.depth[0], POSE, 0, CAMERA)  # (64, 64, 3)
    centre = pts[31:33, 31:33].reshape(-1, 3).mean(axis=0)
    # the camera looks along +x at height 1.3 m, over the 0.5 m high bed onto the wall
    # at x = 8.0; the row below the horizon band hits the bed top or the wall
    assert centre[0] == pytest.approx(8.0, abs=0.05)
    assert centre[1] == pytest.approx(2.0, abs=0.05)
    low = pts[60, 32]  # steeply down: the floor in front of the bed or the bed top
    assert low[2] < 0.55
    assert 5.0 < low[0] < 6.2


def test_value_goes_to_the_cells_the_scored_view_shows(env: NavEnv) -> None:
    obs = env.teleport(POSE)
    navmap = env.navmap
    prints = footprints(obs.views.depth, POSE, CAMERA, navmap, stride=2)
    vm = ValueMap(navmap.shape, ["the bed"])
    scores = np.array([[0.9], [0.0], [0.0], [0.0]])  # only the front view shows a bed
    vm.update(prints, scores)
    value = vm.of("the bed")
    conf = vm.confidence[0]

    def cell(x: float, y: float) -> tuple[int, int]:
        r, c = navmap.world_to_cell(np.array([x, y]))
        return int(r), int(c)

    # straight ahead on the floor before the bed: the front view's score, full confidence
    assert value[cell(5.8, 2.0)] == pytest.approx(0.9)
    assert conf[cell(5.8, 2.0)] == pytest.approx(1.0, abs=0.02)
    # behind the robot (back view scored 0) and inside the bed (occluded: not covered)
    assert value[cell(4.5, 2.0)] == pytest.approx(0.0)
    assert conf[cell(4.5, 2.0)] > 0.9
    assert conf[cell(7.0, 2.0)] == 0.0
    # a second, weaker look from the edge of a view hardly moves a confident value
    vm.update(prints, np.zeros((4, 1)))
    assert value[cell(5.8, 2.0)] == pytest.approx(0.45)  # equal confidence: the mean


def test_fusion_weighs_by_confidence() -> None:
    from clipnav.navigator.mapping.coverage import Footprint

    vm = ValueMap((1, 2), ["p"])
    vm.update([Footprint(np.array([0, 1]), np.array([1.0, 0.5]))], np.array([[0.8]]))
    vm.update([Footprint(np.array([0]), np.array([0.25]))], np.array([[0.0]]))
    # (1 * 0.8 + 0.25 * 0) / 1.25 = 0.64; confidence (1 + 0.0625) / 1.25 = 0.85
    assert vm.value[0, 0, 0] == pytest.approx(0.64)
    assert vm.confidence[0, 0, 0] == pytest.approx(0.85)
    assert vm.value[0, 0, 1] == pytest.approx(0.8)
    with pytest.raises(ConfigError, match=r"scores must be \(n_views=1, n_phrases=1\)"):
        vm.update([Footprint(np.array([0]), np.array([1.0]))], np.zeros((2, 1)))
    with pytest.raises(ConfigError, match="phrase 'q' has no value map"):
        vm.of("q")


def test_confidence_is_one_at_the_centre_and_zero_at_the_edge() -> None:
    c = view_confidence(np.array([0.0, math.pi / 8, math.pi / 4]), math.pi / 2)
    np.testing.assert_allclose(c, [1.0, 0.5, 0.0], atol=1e-12)


def test_explored_map_covers_the_room_around_the_robot(env: NavEnv) -> None:
    obs = env.teleport(POSE)
    explored = ExploredMap(env.navmap)
    explored.update(footprints(obs.views.depth, POSE, CAMERA, env.navmap, stride=2))
    nav = env.navmap.navigable
    bedroom = np.zeros_like(nav)
    (x0, y0), _ = env.navmap.bounds
    cols = (np.arange(nav.shape[1]) + 0.5) * env.navmap.resolution + x0
    bedroom[:, cols > 4.1] = True
    seen_share = (explored.seen & nav & bedroom).sum() / (nav & bedroom).sum()
    assert seen_share > 0.8

    def seen(x: float, y: float) -> bool:
        r, c = env.navmap.world_to_cell(np.array([x, y]))
        return bool(explored.seen[r, c])

    # through the 1 m door: the kitchen straight behind, not the corners beside the door
    assert seen(2.5, 2.0)
    assert not seen(3.6, 3.6) and not seen(3.6, 0.4)
