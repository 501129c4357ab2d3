"""Gymnasium environments (sim/gym_env): check_env, spaces, seeding, actions, registration.

Skipped when gymnasium is not installed, except in CI (CI=true), whose set-up installs the
``gym`` extra: there a missing gymnasium fails the import below.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from collections.abc import Iterator
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import pytest

if find_spec("gymnasium") is None and os.environ.get("CI") != "true":
    pytest.skip(
        "gymnasium is not installed (pip install -e '.[gym]'): Gymnasium checks skipped",
        allow_module_level=True,
    )

import gymnasium as gym
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import (
    ClipNavError,
    ConfigError,
    ControlError,
    MissingDependencyError,
    SceneError,
)
from clipnav.sim.geometry import Pose2D
from clipnav.sim.gym_env import APARTMENT_ID, SCENE_ID, ApartmentEnv, SceneEnv
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene
from gymnasium.utils.env_checker import check_env

import clipnav
from tests.scenes import write_house

SMALL = EnvConfig(robot=RobotConfig(width=32, height=24, depth=True), max_episode_steps=3)
NORMALIZE_HINT = "we recommend using a symmetric and normalized space"


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_house(tmp_path_factory.mktemp("gym") / "house")


@pytest.fixture()
def env(house: Path) -> Iterator[SceneEnv]:
    clipnav.register_envs()
    made = gym.make(SCENE_ID, scene=house, config=SMALL, render_mode="rgb_array")
    yield made.unwrapped
    made.close()


def _checked(env: gym.Env) -> list[str]:
    """check_env's warnings (it raises on a failed check)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught]


def test_scene_env_passes_check_env_with_only_the_metres_action_hint(env: SceneEnv) -> None:
    # the one warning: the waypoint Box is in metres, not normalised to [-1, 1]
    messages = _checked(env)
    assert len(messages) == 1 and NORMALIZE_HINT in messages[0], messages


def test_apartment_env_passes_check_env_and_its_seed_picks_the_apartment(
    tmp_path: Path,
) -> None:
    clipnav.register_envs()
    config = EnvConfig(robot=RobotConfig(width=32, height=24))
    made = gym.make(APARTMENT_ID, seed=1, style="B", directory=tmp_path / "b1", config=config)
    try:
        messages = _checked(made.unwrapped)
        assert len(messages) == 1 and NORMALIZE_HINT in messages[0], messages
        assert load_scene(tmp_path / "b1").meta.name == "apartment_B_0001"
        assert set(made.observation_space.spaces) == {"rgb", "pose"}  # no depth asked for
    finally:
        made.close()
    assert (tmp_path / "b1" / "scene.xml").is_file()  # a given directory is kept
    with pytest.raises(SceneError, match=r"holds 'apartment_B_0001', not 'apartment_A_0002'"):
        ApartmentEnv(seed=2, directory=tmp_path / "b1")


def test_a_temporary_apartment_is_removed_on_close() -> None:
    env = ApartmentEnv(seed=0, config=EnvConfig(robot=RobotConfig(width=16, height=16)))
    directory = env.directory
    assert (directory / "scene.json").is_file() and env.apartment.name == "apartment_A_0000"
    env.close()
    env.close()  # twice is fine
    assert not directory.exists()


def test_spaces_follow_the_robot_config_and_the_navmap_bounds(env: SceneEnv) -> None:
    (x0, y0), (x1, y1) = env.nav.navmap.bounds
    obs = env.observation_space
    assert obs["rgb"].shape == (4, 24, 32, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (4, 24, 32) and obs["depth"].high.max() == env.nav.rig.far
    assert np.allclose(obs["pose"].low, [x0, y0, -np.pi]) and obs["pose"].dtype == np.float32
    assert np.allclose(obs["pose"].high, [x1, y1, np.pi])
    box = env.action_space["waypoint"]
    assert np.allclose(box.low, [x0, y0]) and np.allclose(box.high, [x1, y1])
    assert env.action_space["stop"].n == 2


def test_reset_draws_the_start_like_navenv_from_one_seeded_generator(
    env: SceneEnv, house: Path
) -> None:
    obs, info = env.reset(seed=7)
    nav = NavEnv(load_scene(house, robot=SMALL.robot), SMALL)
    try:
        _, nav_info = nav.reset(seed=7)
    finally:
        nav.close()
    assert info["pose"] == nav_info["pose"]
    pose = info["pose"]
    assert np.allclose(obs["pose"], [pose.x, pose.y, pose.yaw], atol=1e-6)
    again, _ = env.reset(seed=7)
    assert all(np.array_equal(obs[k], again[k]) for k in obs)
    assert env.nav.np_random is env.np_random


def test_step_drives_to_the_waypoint_stop_terminates_and_reward_is_zero(env: SceneEnv) -> None:
    obs, _ = env.reset(options={"pose": (1.0, 1.0, 0.0)})
    assert np.allclose(obs["pose"], [1.0, 1.0, 0.0], atol=1e-6)
    assert env.render().shape == (24, 4 * 32, 3)
    obs, reward, terminated, truncated, info = env.step(
        {"stop": 0, "waypoint": np.array([2.0, 1.0], np.float32)}
    )
    assert info["status"] == "reached" and reward == 0.0 and not (terminated or truncated)
    assert abs(obs["pose"][0] - 2.0) < 0.1 and abs(obs["pose"][1] - 1.0) < 0.1
    _, reward, terminated, truncated, info = env.step({"stop": 1, "waypoint": [0.0, 0.0]})
    assert (reward, terminated, truncated, info["status"]) == (0.0, True, False, "stop")


def test_episodes_truncate_after_max_episode_steps(env: SceneEnv) -> None:
    env.reset(options={"pose": Pose2D(1.0, 1.0, 0.0)})
    flags = [env.step({"stop": 0, "waypoint": [1.0, 1.0]})[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ({"waypoint": [1.0, 1.0]}, "action must be a dict with keys 'stop' (0 or 1)"),
        ({"stop": 2, "waypoint": [1.0, 1.0]}, "action['stop'] must be 0 or 1, got 2"),
        ({"stop": 0, "waypoint": [1.0]}, "action['waypoint'] must be (x, y) metres"),
        ({"stop": 0, "waypoint": [9.0, 1.0]}, "action['waypoint'] (9.000, 1.000) is outside the "
         "scene bounds x [-0.40, 8.45], y [-0.40, 4.40] m"),
    ],
)  # fmt: skip
def test_bad_actions_are_refused_with_the_valid_form(
    env: SceneEnv, action: dict[str, object], message: str
) -> None:
    env.reset(seed=0)
    with pytest.raises(ControlError) as err:
        env.step(action)
    assert str(err.value).startswith(message)


def test_bad_options_and_render_mode_are_refused(env: SceneEnv, house: Path) -> None:
    with pytest.raises(ConfigError, match=r'options\["pose"\] must be a Pose2D or \(x, y, yaw\)'):
        env.reset(options={"pose": (1.0, 1.0)})
    with pytest.raises(ConfigError, match=r"unknown render_mode 'human'; valid: None, 'rgb_array'"):
        SceneEnv(house, SMALL, render_mode="human")


def test_register_envs_is_idempotent_and_names_the_entry_points() -> None:
    assert clipnav.register_envs() == clipnav.register_envs() == (APARTMENT_ID, SCENE_ID)
    assert gym.spec(SCENE_ID).entry_point == "clipnav.sim.gym_env:SceneEnv"
    assert gym.spec(APARTMENT_ID).entry_point == "clipnav.sim.gym_env:ApartmentEnv"
    assert gym.spec(SCENE_ID).max_episode_steps is None  # NavEnv truncates itself


def test_register_envs_without_gymnasium_says_what_to_install() -> None:
    script = (
        "import sys\n"
        "sys.modules['gymnasium'] = None\n"
        "import clipnav\n"
        "from clipnav.sim.errors import MissingDependencyError\n"
        "try:\n"
        "    clipnav.register_envs()\n"
        "except MissingDependencyError as exc:\n"
        "    print(isinstance(exc, ImportError), exc)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == (
        "True clipnav's Gymnasium environments need gymnasium: pip install 'clipnav[gym]' "
        "(from a clone: pip install -e '.[gym]')"
    )
    assert issubclass(MissingDependencyError, ClipNavError)
