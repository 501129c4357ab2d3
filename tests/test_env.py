"""The Gymnasium-style NavEnv (sim/env.py): contract, determinism, cameras, cache."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.control import ControlConfig
from clipnav.sim.env import EnvConfig, NavEnv, navmap_cache_path
from clipnav.sim.errors import ConfigError, ControlError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NAVMAP_FILE, NavMap, NavMapConfig
from clipnav.sim.output import cache_root
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, SceneMeta, load_scene, write_scene_dir
from clipnav.sim.types import STOP, Observation, Stop, Waypoint

# Four tall boxes, one in each direction from the origin, named for the camera that
# should see them with the robot at yaw 0.
MARKERS = {"obj_front": (2.5, 0.0), "obj_left": (0.0, 2.5), "obj_back": (-2.5, 0.0),
           "obj_right": (0.0, -2.5)}  # fmt: skip
ROBOT = RobotConfig(width=64, height=64, segmentation=True)


def make_scene(directory: Path) -> Scene:
    walls = "".join(
        f'<geom name="wall_{i}/a" type="box" size="{sx} {sy} 1.25" pos="{x} {y} 1.25"/>'
        for i, (x, y, sx, sy) in enumerate(
            [
                (4.05, 0, 0.05, 4.1),
                (-4.05, 0, 0.05, 4.1),
                (0, 4.05, 4.0, 0.05),
                (0, -4.05, 4.0, 0.05),
            ]  # fmt: skip
        )
    )
    markers = "".join(
        f'<geom name="{name}/box" type="box" size="0.3 0.3 1.0" pos="{x} {y} 1.0" '
        'rgba="0.8 0.2 0.2 1"/>'
        for name, (x, y) in MARKERS.items()
    )
    body = (
        '<light pos="0 0 3" dir="0 0 -1"/>'
        '<geom name="room_1/floor" type="box" size="4.1 4.1 0.01" pos="0 0 -0.01"/>'
        f"{walls}{markers}"
    )
    xml = f'<mujoco><include file="robot.xml"/><worldbody>{body}</worldbody></mujoco>'
    write_scene_dir(directory, xml, SceneMeta(name="env", source="apartment",
                                              bounds=((-4, -4), (4, 4))))  # fmt: skip
    return load_scene(directory)


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return make_scene(tmp_path_factory.mktemp("env"))


@pytest.fixture(scope="module")
def env(scene: Scene) -> Iterator[NavEnv]:
    with NavEnv(scene, EnvConfig(robot=ROBOT, max_episode_steps=3)) as e:
        yield e


def test_reset_and_step_contract(env: NavEnv) -> None:
    assert env.scene.robot == ROBOT  # recompiled with the configured robot
    start = Pose2D(0.0, 0.0, 0.0)
    obs, info = env.reset(seed=0, options={"pose": start})
    assert isinstance(obs, Observation) and obs.pose == start and env.pose == start
    assert info["start_free"] is True
    assert obs.views.rgb.shape == (4, 64, 64, 3) and obs.views.rgb.dtype == np.uint8
    assert obs.views.segmentation is not None
    assert obs.views.segmentation.shape == (4, 64, 64)
    obs, reward, terminated, truncated, info = env.step(Waypoint(1.0, 1.0))
    assert (reward, terminated, truncated) == (0.0, False, False)
    assert info["status"] == "reached" and info["collisions"] == 0
    assert np.linalg.norm(obs.pose.xy - [1.0, 1.0]) <= ControlConfig().reach_tolerance + 0.01
    assert info["path_length"] == pytest.approx(np.sqrt(2.0), abs=0.15)
    np.testing.assert_array_equal(info["trajectory"][-1], obs.pose.xy)
    assert info["trajectory_time"][0] == 0.0 and len(info["trajectory_yaw"]) == len(
        info["trajectory"]
    )
    _, _, _, _, info2 = env.step(Waypoint(-1.0, 1.0))
    assert info2["trajectory_time"][0] == pytest.approx(info["total_sim_time"])  # since reset
    assert info2["total_path_length"] == info["path_length"] + info2["path_length"]
    assert info2["elapsed_steps"] == 2
    traj = env.trajectory
    np.testing.assert_array_equal(traj[0], [0.0, 0.0])
    np.testing.assert_array_equal(traj[-1], env.pose.xy)
    assert len(traj) == len(info["trajectory"]) + len(info2["trajectory"]) - 1


def test_stop_terminates_without_moving(env: NavEnv) -> None:
    env.reset(options={"pose": Pose2D(0.5, -0.5, 1.0)})
    env.step(Waypoint(0.0, -1.0))
    before = env.pose
    obs, reward, terminated, truncated, info = env.step(STOP)
    assert (terminated, truncated, reward, info["status"]) == (True, False, 0.0, "stop")
    assert obs.pose == before and info["path_length"] == 0.0
    assert Stop() is STOP
    with pytest.raises(ControlError, match="call reset"):
        env.step(Waypoint(0.0, 0.0))


def test_truncated_after_max_episode_steps(env: NavEnv) -> None:
    env.reset(options={"pose": Pose2D(0.0, 0.0, 0.0)})
    flags = [env.step(Waypoint(0.3 * (i + 1), 0.0))[2:4] for i in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_same_seed_and_actions_are_deterministic(env: NavEnv) -> None:
    def episode(seed: int) -> tuple[Pose2D, bytes, bytes]:
        obs, _ = env.reset(seed=seed)
        start = obs.pose
        for _ in range(2):
            x, y = env.np_random.uniform(-1.5, 1.5, size=2)
            obs, *_ = env.step(Waypoint(float(x), float(y)))
        return start, env.trajectory.tobytes(), obs.views.rgb.tobytes()

    first, again = episode(3), episode(3)
    assert first == again
    assert episode(4)[0] != first[0]
    assert env.navmap.is_free(first[0].xy)


def test_four_cameras_look_four_ways(env: NavEnv, scene: Scene) -> None:
    names = list(MARKERS)
    for turn in range(4):  # rotate the base by 90 deg steps; views rotate with it
        obs = env.teleport(Pose2D(0.0, 0.0, turn * np.pi / 2))
        assert obs.views.segmentation is not None
        for cam in range(4):
            seg = obs.views.segmentation[cam]
            labels = {env.scene.label_of_geom(int(g)) or "" for g in np.unique(seg) if g >= 0}
            seen = sorted(labels & set(names))
            assert seen == [names[(cam + turn) % 4]], (turn, cam, labels)


def test_teleport_renders_without_counting(env: NavEnv) -> None:
    env.reset(options={"pose": Pose2D(0.0, 0.0, 0.0)})
    obs = env.teleport(Pose2D(1.0, 2.0, 0.5))
    assert obs.pose == Pose2D(1.0, 2.0, 0.5) == env.pose
    np.testing.assert_array_equal(env.trajectory, [[0.0, 0.0]])


def test_the_navmap_cache_folder_follows_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CLIPNAV_CACHE", str(tmp_path / "cn"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert navmap_cache_path(tmp_path / "s").parent == tmp_path / "cn" / "navmaps"
    monkeypatch.delenv("CLIPNAV_CACHE")
    assert navmap_cache_path(tmp_path / "s").parent == tmp_path / "xdg" / "clipnav" / "navmaps"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_root() == tmp_path / "home" / ".cache" / "clipnav"


def test_navmap_cache_is_written_and_reused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CLIPNAV_CACHE", str(tmp_path / "cache"))
    scene = make_scene(tmp_path / "cached")
    (scene.directory / NAVMAP_FILE).unlink(missing_ok=True)
    before = sorted(p.name for p in scene.directory.rglob("*"))
    config = EnvConfig(robot=ROBOT)
    NavEnv(scene, config).close()
    cache = navmap_cache_path(scene.directory)
    assert cache.is_file() and cache.is_relative_to(tmp_path / "cache")
    assert sorted(p.name for p in scene.directory.rglob("*")) == before  # scene dir untouched
    built = NavMap.load(cache).fingerprint

    def refuse(*args: object, **kwargs: object) -> NavMap:
        raise AssertionError("the cached navmap should have been used")

    with monkeypatch.context() as patch:
        patch.setattr(NavMap, "from_model", refuse)
        with NavEnv(scene, config) as env:
            assert env.navmap.fingerprint == built
    # A different navmap config makes the cache stale: rebuilt and rewritten.
    other = EnvConfig(robot=ROBOT, navmap=NavMapConfig(robot_radius=0.3))
    with NavEnv(scene, other) as env:
        assert env.navmap.config.robot_radius == 0.3
    assert NavMap.load(cache).config.robot_radius == 0.3


def test_errors(env: NavEnv) -> None:
    env.reset(options={"pose": Pose2D(0.0, 0.0, 0.0)})
    with pytest.raises(ControlError, match=r"Waypoint\(x, y\) or STOP"):
        env.step((1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"unknown reset options \['start'\]; valid: \['pose'\]"):
        env.reset(options={"start": Pose2D(0.0, 0.0)})
    with pytest.raises(ConfigError, match="exceeds the robot's actuator limit"):
        EnvConfig(control=ControlConfig(max_speed=RobotConfig().max_speed + 0.1))
    with pytest.raises(ConfigError, match="below the robot's camera_height"):
        EnvConfig(robot=RobotConfig(camera_height=1.8))
    with pytest.raises(ConfigError, match="max_episode_steps"):
        EnvConfig(max_episode_steps=0)
    with pytest.raises(ControlError, match="finite"):
        Waypoint(float("nan"), 0.0)
