"""The value map and frontiers of the value-map navigator in a Rerun recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene, write_scene_dir
from clipnav.tools.evaluation.runner import run_episode
from clipnav.tools.evaluation.success import SuccessChecker
from clipnav.tools.viz.recording import RerunObserver

from tests.test_trace import META, SCENE_XML, Recording, make_episode


def test_value_map_and_frontiers_are_logged_per_decision(tmp_path: Path) -> None:
    robot = RobotConfig(width=32, height=32, depth=True, segmentation=True)
    write_scene_dir(tmp_path / "tiny", SCENE_XML, META, robot)
    with NavEnv(load_scene(tmp_path / "tiny", robot), EnvConfig(robot=robot)) as env:
        nav = ValueMapNavigator(SemanticScorer.from_scene(env.scene), ClipNavConfig(max_steps=3))
        path = tmp_path / "vm.rrd"
        result = run_episode(
            env,
            nav,
            make_episode(instruction="go to the living room and sit on the sofa"),
            SuccessChecker(env.scene, env.data),
            observer=RerunObserver(path, env.scene),
        )
        shape = env.navmap.shape
    rec = Recording(path)
    assert {"/map/value", "/map/frontiers"} <= rec.entities()
    images = rec.rows("/map/value", "Image:buffer")
    assert [t for t, _ in images] == list(range(len(result.decisions)))
    (_, first), *_ = images
    pixels = np.asarray(first[0], dtype=np.uint8).reshape(*shape, 4)
    alpha = pixels[..., 3]
    assert 0 < (alpha > 0).sum() < alpha.size  # explored cells only
    assert set(np.unique(alpha)) <= {0, 170}


def test_value_rgba_flips_rows_and_hides_unexplored() -> None:
    from clipnav.navigator.base import NavigatorMaps
    from clipnav.tools.viz.recording import value_rgba

    value = np.array([[0.0, 1.0], [0.5, 0.5]])
    explored = np.array([[True, True], [False, True]])
    maps = NavigatorMaps(value, explored, np.zeros((0, 2)), np.zeros(0))
    img = value_rgba(maps)
    assert img.shape == (2, 2, 4)
    assert img[1, 0, 3] == 170 and img[0, 0, 3] == 0  # row 0 of the grid is the image's bottom
    assert tuple(img[1, 1, :3]) != tuple(img[1, 0, :3])  # 1.0 and 0.0 differ in colour
    with pytest.raises(ValueError, match=r"frontiers must be \(F, 2\) with F = 1"):
        NavigatorMaps(value, explored, np.zeros((0, 2)), np.zeros(1))
