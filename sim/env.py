"""Gymnasium-style evaluation environment: waypoint actions, four-camera observations.

``reset(*, seed=None, options=None) -> (obs, info)`` and
``step(action) -> (obs, reward, terminated, truncated, info)`` follow the Gymnasium
contract (without depending on gymnasium). An action is a :class:`~sim.types.Waypoint` (drive
there under physics with :func:`sim.control.drive_to`) or :data:`~sim.types.STOP` (end the
episode); the action and observation types live in :mod:`sim.types` (no mujoco).
All randomness comes from ``self.np_random``, seeded by ``reset(seed=...)``.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from clipnav.sim.control import ControlConfig, DriveResult, RobotHandles, drive_to
from clipnav.sim.errors import ConfigError, ControlError, NavMapCacheError, NavMapError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NAVMAP_FILE, NavMap, NavMapConfig
from clipnav.sim.output import cache_root
from clipnav.sim.render import CameraRig, RenderConfig
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.sim.types import Action, Observation, Stop, Waypoint

"""File name of the navmap cache inside a scene directory."""

RESET_OPTIONS = ("pose",)


@dataclass(frozen=True)
class EnvConfig:
    """robot, control, render, navmap: the pieces' configs. max_episode_steps: actions
    per episode before ``truncated``. navmap_cache: read ``DIR/navmap.npz`` or the user
    cache, write only the user cache (:func:`scene_navmap`)."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    navmap: NavMapConfig = field(default_factory=NavMapConfig)
    max_episode_steps: int = 50
    navmap_cache: bool = True

    def __post_init__(self) -> None:
        for name, kind in (
            ("robot", RobotConfig),
            ("control", ControlConfig),
            ("render", RenderConfig),
            ("navmap", NavMapConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"EnvConfig.{name} must be a {kind.__name__}")
        if not isinstance(self.max_episode_steps, int) or self.max_episode_steps < 1:
            raise ConfigError(
                f"max_episode_steps must be a positive int, got {self.max_episode_steps!r}"
            )
        if self.control.max_speed > self.robot.max_speed:
            raise ConfigError(
                f"control.max_speed={self.control.max_speed} m/s exceeds the robot's "
                f"actuator limit robot.max_speed={self.robot.max_speed} m/s"
            )
        if self.navmap.band[1] < self.robot.camera_height:
            raise ConfigError(
                f"navmap.band top {self.navmap.band[1]} m is below the robot's camera_height "
                f"{self.robot.camera_height} m: obstacles the mast hits would be missed"
            )
        if self.control.max_yaw_rate > self.robot.max_yaw_rate:
            raise ConfigError(
                f"control.max_yaw_rate={self.control.max_yaw_rate} rad/s exceeds the robot's "
                f"actuator limit robot.max_yaw_rate={self.robot.max_yaw_rate} rad/s"
            )


class NavEnv:
    """One scene, one robot: MjModel, MjData, CameraRig and NavMap.

    If ``scene.robot`` differs from ``config.robot`` the scene is recompiled with
    ``config.robot``. The NavMap comes from ``navmap`` if given, else from the scene
    directory's ``navmap.npz`` when its fingerprint matches, else it is built (and the
    cache written when ``config.navmap_cache``).
    """

    def __init__(
        self, scene: Scene, config: EnvConfig = EnvConfig(), *, navmap: NavMap | None = None
    ) -> None:
        if scene.robot != config.robot:
            scene = load_scene(scene.directory, robot=config.robot)
        self.scene = scene
        self.config = config
        self.model: mujoco.MjModel = scene.model
        self.data = mujoco.MjData(self.model)
        self.handles = RobotHandles.of(self.model)
        self.navmap = navmap if navmap is not None else self._navmap()
        self.rig = CameraRig(self.model, config.robot, config.render)
        self.np_random = np.random.default_rng()
        self._elapsed = 0
        self._episode_over = True
        self._trajectory: list[np.ndarray] = []
        self._total_length = 0.0
        self._total_collisions = 0
        self._total_sim_time = 0.0

    def _navmap(self) -> NavMap:
        return scene_navmap(self.scene, self.config)

    # ---- Gymnasium contract

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode at ``options["pose"]`` (a Pose2D), else at a uniformly drawn
        navigable cell centre with uniform yaw. info: pose, start_free (navigable?)."""
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ConfigError(f"unknown reset options {unknown}; valid: {list(RESET_OPTIONS)}")
        pose = options.get("pose")
        if pose is None:
            points = self.navmap.free_points()
            x, y = points[int(self.np_random.integers(len(points)))]
            pose = Pose2D(float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi)))
        elif not isinstance(pose, Pose2D):
            raise ConfigError(f'options["pose"] must be a Pose2D, got {type(pose).__name__}')
        mujoco.mj_resetData(self.model, self.data)
        self.handles.set_pose(self.model, self.data, pose)
        self._elapsed = 0
        self._episode_over = False
        self._trajectory = [np.array([[pose.x, pose.y]])]
        self._total_length = 0.0
        self._total_collisions = 0
        self._total_sim_time = 0.0
        info = {"pose": pose, "start_free": self.navmap.is_free(pose.xy)}
        return self._observe(), info

    def step(self, action: Action) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply one action. reward is always 0.0 (an evaluation environment).

        info: status ("reached" | "blocked" | "timeout", or "stop"), path_length and
        collisions of this step, total_path_length, total_collisions, trajectory (K, 2)
        of this step with trajectory_yaw (K,) radians and trajectory_time (K,) seconds
        since reset, sim_time and total_sim_time (s), elapsed_steps, pose.
        """
        if self._episode_over:
            raise ControlError("the episode is over (or never started); call reset() first")
        if isinstance(action, Stop):
            result = None
        elif isinstance(action, Waypoint):
            result = drive_to(self.model, self.data, action.xy, self.config.control)
        else:
            raise ControlError(f"action must be Waypoint(x, y) or STOP, got {action!r}")
        self._elapsed += 1
        terminated = result is None
        truncated = not terminated and self._elapsed >= self.config.max_episode_steps
        self._episode_over = terminated or truncated
        info = self._account(result)
        return self._observe(), 0.0, terminated, truncated, info

    def _account(self, result: DriveResult | None) -> dict[str, Any]:
        pose = self.pose
        start_time = self._total_sim_time
        if result is None:
            status, length, collisions, sim_time = "stop", 0.0, 0, 0.0
            segment = np.array([[pose.x, pose.y]])
            seg_yaw, seg_time = np.array([pose.yaw]), np.zeros(1)
        else:
            status, length = result.status, result.path_length
            collisions, sim_time, segment = result.collisions, result.sim_time, result.trajectory
            seg_yaw, seg_time = result.trajectory_yaw, result.trajectory_time
            self._trajectory.append(segment[1:])
        self._total_length += length
        self._total_collisions += collisions
        self._total_sim_time += sim_time
        return {
            "status": status,
            "path_length": length,
            "total_path_length": self._total_length,
            "collisions": collisions,
            "total_collisions": self._total_collisions,
            "trajectory": segment,
            "trajectory_yaw": seg_yaw,
            "trajectory_time": start_time + seg_time,  # s since reset
            "sim_time": sim_time,
            "total_sim_time": self._total_sim_time,
            "elapsed_steps": self._elapsed,
            "pose": pose,
        }

    # ---- state and rendering

    @property
    def pose(self) -> Pose2D:
        """The robot's current pose."""
        return self.handles.pose(self.data)

    @property
    def trajectory(self) -> np.ndarray:
        """(K, 2) positions of this episode so far, metres (start first)."""
        if not self._trajectory:
            return np.zeros((0, 2))
        return np.concatenate(self._trajectory)

    def teleport(self, pose: Pose2D) -> Observation:
        """Move the robot to ``pose`` at rest and render it. Not an action: the step
        count, path length and trajectory are left as they were (meant for rendering
        chosen poses, not for agents)."""
        self.handles.set_pose(self.model, self.data, pose)
        return self._observe()

    def _observe(self) -> Observation:
        return Observation(views=self.rig.render(self.data), pose=self.pose)

    def close(self) -> None:
        """Free the renderers' GL contexts."""
        self.rig.close()

    def __enter__(self) -> NavEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def navmap_cache_path(directory: Path) -> Path:
    """Where the navmap of the scene in ``directory`` is cached when the scene directory has
    no current ``navmap.npz`` of its own: ``$CLIPNAV_CACHE/navmaps/NAME-HASH.npz``
    (``$CLIPNAV_CACHE`` defaults to ``$XDG_CACHE_HOME/clipnav``, else ``~/.cache/clipnav``;
    HASH: of the directory's absolute path). A scene directory is never written into."""
    resolved = Path(directory).resolve()
    digest = hashlib.sha256(str(resolved).encode()).hexdigest()[:16]
    return cache_root() / "navmaps" / f"{resolved.name}-{digest}.npz"


def stored_navmap(directory: Path) -> NavMap:
    """The navmap stored for the scene in ``directory`` (its own ``navmap.npz``, written by
    the command that made the scene, else the cache of :func:`navmap_cache_path`), without
    checking it against the geometry; NavMapError when there is none."""
    for path in (Path(directory) / NAVMAP_FILE, navmap_cache_path(directory)):
        if path.is_file():
            return NavMap.load(path)
    raise NavMapError(
        f"{directory} has no stored navmap ({NAVMAP_FILE}, or {navmap_cache_path(directory)}); "
        "run an episode in it first"
    )


def scene_navmap(scene: Scene, config: EnvConfig = EnvConfig()) -> NavMap:
    """The scene's NavMap: its directory's ``navmap.npz`` (read, never written) or the user
    cache (:func:`navmap_cache_path`) when the fingerprint matches, else built from
    ``scene.model`` (and the user cache written when ``config.navmap_cache``)."""
    cfg = config.navmap
    if config.navmap_cache:
        for path in (scene.directory / NAVMAP_FILE, navmap_cache_path(scene.directory)):
            if not path.is_file():
                continue
            try:
                return NavMap.load(path, model=scene.model, config=cfg)
            except NavMapCacheError:
                raise  # unreadable: said, not silently replaced
            except NavMapError:
                pass  # stale (another scene, config or format): rebuilt below
    navmap = NavMap.from_model(scene.model, cfg)
    if config.navmap_cache:
        path = navmap_cache_path(scene.directory)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            navmap.save(path)
        except OSError as exc:
            warnings.warn(f"could not write navmap cache {path}: {exc}", stacklevel=3)
    return navmap
