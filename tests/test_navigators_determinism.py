"""Same seed, same trajectory: every navigator, with its options, on the test house."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from clipnav.navigator.base import Navigator
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.tools.evaluation.runner import run_episode
from clipnav.tools.evaluation.success import SuccessChecker

from tests.scenes import house_episodes, write_house

ROBOT = RobotConfig(width=64, height=64, depth=True, segmentation=True)

NAVIGATORS: dict[str, Callable[[Scene], Navigator]] = {
    "random": lambda s: RandomWalk(RandomWalkConfig(steps=3)),
    "clip-nav": lambda s: ClipNav(SemanticScorer.from_scene(s), ClipNavConfig(max_steps=4)),
    "seq-clip-nav+options": lambda s: ClipNav(
        SemanticScorer.from_scene(s),
        ClipNavConfig(
            max_steps=4, sequence=True, continuous=ContinuousConfig(approach=True, memory=True)
        ),
    ),
    "value-map": lambda s: ValueMapNavigator(
        SemanticScorer.from_scene(s), ClipNavConfig(max_steps=4), ValueMapConfig()
    ),
}


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[NavEnv, list]]:
    d: Path = write_house(tmp_path_factory.mktemp("det") / "house")
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as env:
        yield env, house_episodes(d, env.navmap)


@pytest.mark.parametrize("name", sorted(NAVIGATORS))
def test_same_seed_same_trajectory(house: tuple[NavEnv, list], name: str) -> None:
    env, episodes = house
    checker = SuccessChecker(env.scene, env.data)
    runs = []
    for _ in range(2):
        nav = NAVIGATORS[name](env.scene)  # a fresh navigator: nothing carried over
        result = run_episode(env, nav, episodes[0], checker, seed=7)
        runs.append((result.trajectory, [d["action"] for d in result.decisions]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]
    assert len(runs[0][0]) > 1  # it moved
