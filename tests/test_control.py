"""The waypoint controller of sim/control.py under physics, in a walled room."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from clipnav.sim.control import ControlConfig, RobotHandles, drive_to, turn_to
from clipnav.sim.errors import ConfigError, ControlError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import BASE_RADIUS, RobotConfig
from clipnav.sim.scene import Scene, SceneMeta, load_scene, write_scene_dir

WALL_X = 2.0
"""Inner face of the room's +x wall, metres (the room is [-2, 2] x [-1.5, 1.5])."""


def box(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> str:
    size = " ".join(f"{(b - a) / 2:.4f}" for a, b in zip(lo, hi, strict=True))
    pos = " ".join(f"{(a + b) / 2:.4f}" for a, b in zip(lo, hi, strict=True))
    return f'<geom name="{name}" type="box" size="{size}" pos="{pos}"/>'


@pytest.fixture(scope="module")
def room(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    x0, y0, x1, y1, t, h = -2.0, -1.5, WALL_X, 1.5, 0.1, 2.5
    body = "".join(
        [
            box("wall_1/a", (x0 - t, y0 - t, 0), (x0, y1 + t, h)),
            box("wall_2/a", (x1, y0 - t, 0), (x1 + t, y1 + t, h)),
            box("wall_3/a", (x0, y0 - t, 0), (x1, y0, h)),
            box("wall_4/a", (x0, y1, 0), (x1, y1 + t, h)),
            box("room_1/floor", (x0 - t, y0 - t, -0.02), (x1 + t, y1 + t, 0)),
        ]
    )
    directory = tmp_path_factory.mktemp("room")
    xml = f'<mujoco><include file="robot.xml"/><worldbody>{body}</worldbody></mujoco>'
    write_scene_dir(directory, xml, SceneMeta(name="room", source="apartment",
                                              bounds=((x0, y0), (x1, y1))))  # fmt: skip
    return load_scene(directory)


def placed(scene: Scene, pose: Pose2D) -> mujoco.MjData:
    data = mujoco.MjData(scene.model)
    RobotHandles.of(scene.model).set_pose(scene.model, data, pose)
    return data


def test_reaches_a_waypoint_across_the_room(room: Scene) -> None:
    config = ControlConfig()
    data = placed(room, Pose2D(-1.5, -1.0, math.pi / 2))  # facing away from the target
    target = np.array([1.5, 1.0])
    result = drive_to(room.model, data, target, config)
    assert result.status == "reached" and result.reached
    final = RobotHandles.of(room.model).pose(data)
    assert final == result.final_pose
    assert np.linalg.norm(final.xy - target) <= config.reach_tolerance + 0.01
    straight = math.hypot(3.0, 2.0)
    assert straight - config.reach_tolerance - 0.05 <= result.path_length <= straight * 1.1
    assert result.collisions == 0
    np.testing.assert_array_equal(result.trajectory[0], [-1.5, -1.0])
    np.testing.assert_array_equal(result.trajectory[-1], final.xy)
    assert result.trajectory.shape[1] == 2 and len(result.trajectory) > 10
    assert result.sim_time == pytest.approx(result.steps * room.model.opt.timestep)
    assert result.sim_time < 20.0


@pytest.mark.parametrize("stop_on_collision", [True, False])
def test_driving_into_a_wall_is_blocked_and_never_crosses_it(
    room: Scene, stop_on_collision: bool
) -> None:
    config = ControlConfig(
        stop_on_collision=stop_on_collision, control_period=0.002, sample_interval=0.002
    )
    data = placed(room, Pose2D(0.5, 0.0, 0.0))
    result = drive_to(room.model, data, (WALL_X + 1.0, 0.0), config)
    assert result.status == "blocked"
    assert result.collisions >= 1
    # Sampled every physics step, the base's rim penetrates the soft contact by at most
    # a few millimetres (0.1 mm at rest under the 150 N force limit) and never crosses.
    assert result.trajectory[:, 0].max() + BASE_RADIUS <= WALL_X + 0.005
    assert result.trajectory[:, 0].max() + BASE_RADIUS >= WALL_X - 0.02  # it got there
    if not stop_on_collision:  # pushed for stall_time against the wall
        assert result.sim_time >= config.stall_time


def test_same_state_gives_a_bit_identical_trajectory(room: Scene) -> None:
    runs = []
    for _ in range(2):
        data = placed(room, Pose2D(1.0, 1.0, -2.0))
        result = drive_to(room.model, data, (-1.2, -0.9))
        runs.append((result, data.qpos.copy(), data.qvel.copy()))
    (a, qa, va), (b, qb, vb) = runs
    assert a.trajectory.tobytes() == b.trajectory.tobytes()
    assert qa.tobytes() == qb.tobytes() and va.tobytes() == vb.tobytes()
    assert (a.path_length, a.steps, a.collisions) == (b.path_length, b.steps, b.collisions)


def test_turn_to(room: Scene) -> None:
    config = ControlConfig()
    data = placed(room, Pose2D(0.0, 0.0, 0.0))
    result = turn_to(room.model, data, 3.0, config)
    assert result.status == "reached"
    assert abs(result.final_pose.yaw - 3.0) <= config.yaw_tolerance + 0.01
    assert np.linalg.norm(result.final_pose.xy) < 0.01  # in place


def test_samples_carry_yaw_and_time(room: Scene) -> None:
    config = ControlConfig()
    data = placed(room, Pose2D(0.0, 0.0, 0.0))
    turn = turn_to(room.model, data, 3.0, config)
    k = len(turn.trajectory)
    assert turn.trajectory_yaw.shape == (k,) and turn.trajectory_time.shape == (k,)
    assert turn.trajectory_time[0] == 0.0 and turn.trajectory_time[-1] == pytest.approx(
        turn.sim_time
    )
    assert np.all(np.diff(turn.trajectory_time) > 0)
    # turning in place: the position hardly moves while the yaw sweeps to the target
    assert np.ptp(turn.trajectory[:, 0]) < 0.01 and turn.trajectory_yaw[0] == 0.0
    assert turn.trajectory_yaw[-1] == pytest.approx(turn.final_pose.yaw)
    assert np.ptp(turn.trajectory_yaw) > 2.5


def test_timeout(room: Scene) -> None:
    data = placed(room, Pose2D(-1.5, 0.0, 0.0))
    result = drive_to(room.model, data, (1.5, 0.0), ControlConfig(timeout=1.0, settle_time=0))
    assert result.status == "timeout"
    assert result.sim_time == pytest.approx(1.0, abs=0.03)


def test_errors(room: Scene) -> None:
    with pytest.raises(ConfigError, match="max_speed"):
        ControlConfig(max_speed=0.0)
    with pytest.raises(ConfigError, match="sample_interval"):
        ControlConfig(sample_interval=0.01, control_period=0.02)
    data = placed(room, Pose2D(0.0, 0.0, 0.0))
    with pytest.raises(ControlError, match="finite"):
        drive_to(room.model, data, (np.nan, 0.0))
    limit = RobotConfig().max_speed
    with pytest.raises(ControlError, match="exceeds the actuator's ctrlrange"):
        drive_to(room.model, data, (1.0, 0.0), ControlConfig(max_speed=limit + 0.1))
    bare = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ControlError, match="include robot.xml"):
        drive_to(bare, mujoco.MjData(bare), (1.0, 0.0))
