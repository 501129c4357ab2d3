"""Drive the planar base to a waypoint (or a heading) under physics.

The base has three velocity actuators on world-frame joints (``robot/vx``, ``robot/vy``,
``robot/wz``). The controller commands a forward speed ``v`` and a yaw rate ``w`` and
maps them to ``vx = v cos(yaw)``, ``vy = v sin(yaw)``, so the base moves like a
differential drive (non-holonomic by control): turn toward the target, drive, slow down.

Walls cannot be crossed: the actuators' force limit (150 N in ``sim/robot.py``) against
MuJoCo's default soft contact (solref 0.02 s, solimp 0.9-0.95, a ~21 kg base) leaves a
steady penetration of ~0.1 mm (measured) and ~3 mm transiently on a 0.5 m/s impact; at
0.6 m/s the base moves 1.2 mm per 2 ms step, far less than a 0.1 m wall.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
from clipnav.sim.errors import ConfigError, ControlError
from clipnav.sim.geometry import Pose2D, wrap_angle
from numpy.typing import ArrayLike

DriveStatus = Literal["reached", "blocked", "timeout"]


@dataclass(frozen=True)
class ControlConfig:
    """Waypoint controller parameters.

    max_speed: forward speed limit, m/s. max_yaw_rate: rad/s.
    heading_gain: yaw rate per radian of heading error, 1/s.
    min_speed: forward speed floor while driving (avoids creeping to the target), m/s.
    reach_tolerance: a waypoint is reached within this distance, metres.
    yaw_tolerance: ``turn_to`` is done within this heading error, radians.
    turn_in_place_angle: above this heading error the base turns without driving; below
    it the forward speed shrinks linearly with the error, rad.
    slow_down_radius: speed ramps linearly to ``min_speed`` inside it, metres.
    stall_time: "blocked" when no progress for this long, s; progress is the distance to
    the target shrinking by ``stall_distance`` (m) or the heading error by
    ``stall_angle`` (rad). stop_on_collision: "blocked" at the first new contact.
    timeout: give up after this much simulated time, s.
    control_period: the command is recomputed this often (rounded to whole physics
    steps), s. sample_interval: trajectory sampling period, s.
    settle_time: zero command held at the end so the base comes to rest, s.
    """

    max_speed: float = 0.5
    max_yaw_rate: float = 1.5
    heading_gain: float = 3.0
    min_speed: float = 0.05
    reach_tolerance: float = 0.1
    yaw_tolerance: float = 0.05
    turn_in_place_angle: float = 0.35
    slow_down_radius: float = 0.5
    stall_time: float = 1.5
    stall_distance: float = 0.02
    stall_angle: float = 0.05
    stop_on_collision: bool = True
    timeout: float = 60.0
    control_period: float = 0.02
    sample_interval: float = 0.1
    settle_time: float = 0.2

    def __post_init__(self) -> None:
        positive = (
            "max_speed", "max_yaw_rate", "heading_gain", "reach_tolerance", "yaw_tolerance",
            "turn_in_place_angle", "slow_down_radius", "stall_time", "stall_distance",
            "stall_angle", "timeout", "control_period", "sample_interval",
        )  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"ControlConfig.{name} must be a positive number, got {value!r}")
        if not 0 <= self.min_speed <= self.max_speed:
            raise ConfigError(
                f"min_speed must be in [0, max_speed={self.max_speed}] m/s, got {self.min_speed}"
            )
        if self.turn_in_place_angle > math.pi:
            raise ConfigError(
                f"turn_in_place_angle must be <= pi rad, got {self.turn_in_place_angle}"
            )
        if self.sample_interval < self.control_period:
            raise ConfigError(
                f"sample_interval ({self.sample_interval} s) must be >= control_period "
                f"({self.control_period} s)"
            )
        if not 0 <= self.settle_time <= self.timeout:
            raise ConfigError(f"settle_time must be in [0, timeout] s, got {self.settle_time}")


@dataclass(frozen=True)
class DriveResult:
    """Outcome of :func:`drive_to` / :func:`turn_to`.

    path_length: metres travelled (sum of per-control-step displacements).
    collisions: contact onsets between robot geoms and other geoms (checked every
    control period; contacts already present at the start do not count).
    trajectory: (K, 2) positions, metres, every ``sample_interval`` incl. start and end;
    trajectory_yaw: (K,) base yaw at those samples, radians; trajectory_time: (K,) seconds
    since the drive began. sim_time: simulated seconds. steps: physics steps taken.
    """

    status: DriveStatus
    path_length: float
    collisions: int
    trajectory: np.ndarray
    sim_time: float
    steps: int
    final_pose: Pose2D
    trajectory_yaw: np.ndarray
    trajectory_time: np.ndarray

    @property
    def reached(self) -> bool:
        return self.status == "reached"


@dataclass(frozen=True)
class RobotHandles:
    """Addresses of the base's joints and actuators in one model."""

    qpos: np.ndarray  # (3,) qpos addresses of robot/x, robot/y, robot/yaw
    qvel: np.ndarray  # (3,) dof addresses
    ctrl: np.ndarray  # (3,) actuator ids of robot/vx, robot/vy, robot/wz
    body: int
    origin: np.ndarray  # (2,) world xy of the robot body at qpos = 0, metres
    robot_geom: np.ndarray  # (ngeom,) bool, geoms of the robot's subtree

    @classmethod
    def of(cls, model: mujoco.MjModel) -> RobotHandles:
        obj = mujoco.mjtObj
        missing = [
            n
            for n, t in (
                ("robot/x", obj.mjOBJ_JOINT),
                ("robot/y", obj.mjOBJ_JOINT),
                ("robot/yaw", obj.mjOBJ_JOINT),
                ("robot/vx", obj.mjOBJ_ACTUATOR),
                ("robot/vy", obj.mjOBJ_ACTUATOR),
                ("robot/wz", obj.mjOBJ_ACTUATOR),
                ("robot", obj.mjOBJ_BODY),
            )  # fmt: skip
            if mujoco.mj_name2id(model, t, n) < 0
        ]
        if missing:
            raise ControlError(
                f"model lacks the robot's {missing}; include robot.xml in the scene "
                '(<include file="robot.xml"/>)'
            )
        joints = [model.joint(n).id for n in ("robot/x", "robot/y", "robot/yaw")]
        body = model.body("robot").id
        in_robot = np.zeros(model.nbody, dtype=bool)
        for b in range(model.nbody):
            node = b
            while node > 0 and node != body:
                node = int(model.body_parentid[node])
            in_robot[b] = node == body
        return cls(
            qpos=model.jnt_qposadr[joints].copy(),
            qvel=model.jnt_dofadr[joints].copy(),
            ctrl=np.array([model.actuator(n).id for n in ("robot/vx", "robot/vy", "robot/wz")]),
            body=body,
            origin=model.body_pos[body][:2].copy(),
            robot_geom=in_robot[model.geom_bodyid],
        )

    def pose(self, data: mujoco.MjData) -> Pose2D:
        q = data.qpos[self.qpos]
        return Pose2D(float(self.origin[0] + q[0]), float(self.origin[1] + q[1]), float(q[2]))

    def set_pose(self, model: mujoco.MjModel, data: mujoco.MjData, pose: Pose2D) -> None:
        """Place the base at ``pose`` at rest (velocities and commands zeroed), mj_forward."""
        data.qpos[self.qpos] = (pose.x - self.origin[0], pose.y - self.origin[1], pose.yaw)
        data.qvel[self.qvel] = 0.0
        data.ctrl[self.ctrl] = 0.0
        mujoco.mj_forward(model, data)

    def contacts(self, data: mujoco.MjData) -> set[tuple[int, int]]:
        """(robot geom, other geom) pairs in contact now."""
        pairs = data.contact.geom[: data.ncon]
        if not len(pairs):
            return set()
        a, b = self.robot_geom[pairs[:, 0]], self.robot_geom[pairs[:, 1]]
        out = {(int(g0), int(g1)) for g0, g1 in pairs[a & ~b]}
        out |= {(int(g1), int(g0)) for g0, g1 in pairs[b & ~a]}
        return out


# A command law maps the pose to (forward m/s, yaw rad/s, finished, progress), where
# progress is (distance m, |heading error| rad): quantities that should shrink.
_Law = Callable[[Pose2D], tuple[float, float, bool, tuple[float, float]]]


def _check_limits(model: mujoco.MjModel, handles: RobotHandles, config: ControlConfig) -> None:
    for act, limit, name in (
        (handles.ctrl[0], config.max_speed, "max_speed"),
        (handles.ctrl[2], config.max_yaw_rate, "max_yaw_rate"),
    ):
        if model.actuator_ctrllimited[act] and limit > model.actuator_ctrlrange[act][1] + 1e-9:
            raise ControlError(
                f"ControlConfig.{name}={limit} exceeds the actuator's ctrlrange "
                f"{model.actuator_ctrlrange[act][1]}; lower it or raise RobotConfig's limit"
            )


class _Track:
    """Pose, distance travelled, contacts and samples of one drive, advanced one control
    period at a time (the same bookkeeping while driving and while settling)."""

    def __init__(self, handles: RobotHandles, data: mujoco.MjData, period: float, every: int):
        self.handles, self.period, self.every = handles, period, every
        self.pose = handles.pose(data)
        self.tick, self.length = 0, 0.0
        self.xy = [(self.pose.x, self.pose.y)]
        self.yaw, self.time = [self.pose.yaw], [0.0]
        self.touching = handles.contacts(data)  # contacts at the start are not onsets

    def sample(self) -> None:
        self.xy.append((self.pose.x, self.pose.y))
        self.yaw.append(self.pose.yaw)
        self.time.append(self.tick * self.period)

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData, substeps: int) -> int:
        """Step one control period; returns the number of contact onsets."""
        mujoco.mj_step(model, data, substeps)
        self.tick += 1
        new = self.handles.pose(data)
        self.length += math.hypot(new.x - self.pose.x, new.y - self.pose.y)
        self.pose = new
        if self.tick % self.every == 0:
            self.sample()
        now = self.handles.contacts(data)
        onsets = len(now - self.touching)
        self.touching = now
        return onsets


def _run(
    model: mujoco.MjModel, data: mujoco.MjData, config: ControlConfig, law: _Law
) -> DriveResult:
    """Closed loop: every control period evaluate ``law``, command, step, watch contacts."""
    handles = RobotHandles.of(model)
    _check_limits(model, handles, config)
    mujoco.mj_forward(model, data)  # fresh contacts; does not change the state
    dt = float(model.opt.timestep)
    substeps = max(1, round(config.control_period / dt))
    period = substeps * dt
    sample_every = max(1, round(config.sample_interval / period))
    max_ticks = int(math.ceil(config.timeout / period))
    stall_ticks = int(math.ceil(config.stall_time / period))

    track = _Track(handles, data, period, sample_every)
    collisions = 0
    status: DriveStatus = "timeout"
    ref = (math.inf, math.inf)
    last_progress = 0
    while track.tick < max_ticks:
        v, w, done, progress = law(track.pose)
        if done:
            status = "reached"
            break
        if progress[0] <= ref[0] - config.stall_distance or progress[1] <= ref[1] - (
            config.stall_angle
        ):
            ref, last_progress = progress, track.tick
        elif track.tick - last_progress >= stall_ticks:
            status = "blocked"
            break
        c, s = math.cos(track.pose.yaw), math.sin(track.pose.yaw)
        data.ctrl[handles.ctrl] = (v * c, v * s, w)
        onsets = track.advance(model, data, substeps)
        collisions += onsets
        if onsets and config.stop_on_collision:
            status = "blocked"
            break

    data.ctrl[handles.ctrl] = 0.0
    settle_ticks = int(round(config.settle_time / period))
    for _ in range(settle_ticks):
        collisions += track.advance(model, data, substeps)
    pose, tick = track.pose, track.tick
    if track.xy[-1] != (pose.x, pose.y):
        track.sample()
    return DriveResult(
        status=status,
        path_length=track.length,
        collisions=collisions,
        trajectory=np.asarray(track.xy, dtype=np.float64),
        sim_time=tick * period,
        steps=tick * substeps,
        final_pose=pose,
        trajectory_yaw=np.asarray(track.yaw, dtype=np.float64),
        trajectory_time=np.asarray(track.time, dtype=np.float64),
    )


def drive_to(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_xy: ArrayLike,
    config: ControlConfig = ControlConfig(),
) -> DriveResult:
    """Drive the base to ``target_xy`` (metres, world frame); advances ``data``.

    Heading error ``e = wrap(atan2(dy, dx) - yaw)``; yaw rate ``clip(heading_gain * e)``;
    forward speed ``max(min_speed, max_speed * min(1, d / slow_down_radius))`` scaled by
    ``1 - |e| / turn_in_place_angle`` (0 beyond: turn in place), which keeps the base
    within a few centimetres of the straight line to the target.
    Deterministic: the same state and target give a bit-identical result.
    """
    target = np.asarray(target_xy, dtype=np.float64)
    if target.shape != (2,) or not np.all(np.isfinite(target)):
        raise ControlError(f"target_xy must be a finite (x, y) in metres, got {target_xy!r}")
    tx, ty = float(target[0]), float(target[1])

    def law(pose: Pose2D) -> tuple[float, float, bool, tuple[float, float]]:
        dx, dy = tx - pose.x, ty - pose.y
        dist = math.hypot(dx, dy)
        if dist <= config.reach_tolerance:
            return 0.0, 0.0, True, (dist, 0.0)
        err = wrap_angle(math.atan2(dy, dx) - pose.yaw)
        w = min(max(config.heading_gain * err, -config.max_yaw_rate), config.max_yaw_rate)
        if abs(err) > config.turn_in_place_angle:
            return 0.0, w, False, (dist, abs(err))
        ramp = config.max_speed * min(1.0, dist / config.slow_down_radius)
        scale = 1.0 - abs(err) / config.turn_in_place_angle
        return max(config.min_speed, ramp) * scale, w, False, (dist, abs(err))

    return _run(model, data, config, law)


def turn_to(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    yaw: float,
    config: ControlConfig = ControlConfig(),
) -> DriveResult:
    """Turn in place to ``yaw`` (radians, counter-clockwise from +x) within
    ``yaw_tolerance``; yaw rate ``clip(heading_gain * wrap(yaw - current))``."""
    if not math.isfinite(yaw):
        raise ControlError(f"yaw must be finite radians, got {yaw!r}")

    def law(pose: Pose2D) -> tuple[float, float, bool, tuple[float, float]]:
        err = wrap_angle(yaw - pose.yaw)
        if abs(err) <= config.yaw_tolerance:
            return 0.0, 0.0, True, (0.0, abs(err))
        w = min(max(config.heading_gain * err, -config.max_yaw_rate), config.max_yaw_rate)
        return 0.0, w, False, (0.0, abs(err))

    return _run(model, data, config, law)
