"""Gymnasium environments over :class:`sim.env.NavEnv` (the optional ``gym`` extra).

The only module of clipnav that imports gymnasium. :func:`register_envs` (also
``clipnav.register_envs()``) registers two ids; Gymnasium 1.x loads no plugin entry points,
so registering is explicit:

- ``clipnav/Scene-v0``: ``gym.make("clipnav/Scene-v0", scene="scenes/apartment_A_0000")``,
  a scene directory written by ``clipnav apartment`` or ``clipnav import``.
- ``clipnav/Apartment-v0``: ``gym.make("clipnav/Apartment-v0", seed=3, style="B")``, a
  generated apartment. The apartment is fixed for the environment's life (its ``seed`` and
  ``style`` pick it, as a level); ``reset(seed=...)`` picks the start pose in it.

Observation, a Dict: ``rgb`` (4, H, W, 3) uint8, the cameras in ``CAMERA_NAMES`` order
(front, left, back, right); ``depth`` (4, H, W) float32 metres when ``RobotConfig.depth``;
``pose`` (3,) float32: x, y metres and yaw radians in [-pi, pi].
Action, a Dict: ``waypoint`` (2,) float32, x, y metres within the navmap's bounds (the
robot drives there under physics until reached, blocked or timed out), and ``stop``
(Discrete(2)): 1 ends the episode where the robot stands (the waypoint is then ignored).
Reward: always 0.0 (an evaluation environment; score episodes with clipnav's metrics).
``terminated`` after STOP, ``truncated`` after ``EnvConfig.max_episode_steps`` actions;
``info`` is NavEnv's (status, path length, collisions, trajectory, pose).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from clipnav.sim.errors import MissingDependencyError

try:
    import gymnasium
    from gymnasium import spaces
except ModuleNotFoundError as exc:  # pragma: no cover - exercised in a subprocess test
    raise MissingDependencyError(
        "clipnav's Gymnasium environments need gymnasium: pip install 'clipnav[gym]' "
        "(from a clone: pip install -e '.[gym]')"
    ) from exc
import numpy as np
from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError, ControlError, SceneError
from clipnav.sim.geometry import Pose2D, wrap_angle
from clipnav.sim.scene import load_meta, load_scene
from clipnav.sim.types import STOP, Action, Observation, Waypoint

SCENE_ID = "clipnav/Scene-v0"
APARTMENT_ID = "clipnav/Apartment-v0"
ENV_IDS = (APARTMENT_ID, SCENE_ID)

Obs = dict[str, Any]
"""An observation: "rgb", "pose" and maybe "depth" arrays (module docstring)."""


class SceneEnv(gymnasium.Env[Obs, dict[str, Any]]):
    """One scene directory as a Gymnasium environment (module docstring).

    scene: the directory. config: the NavEnv's (robot cameras, depth, controller,
    ``max_episode_steps``). render_mode: None or "rgb_array" (the four views side by side,
    (H, 4 W, 3) uint8). reset options: ``pose``, a Pose2D or (x, y, yaw) metres/radians.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        scene: str | Path,
        config: EnvConfig = EnvConfig(),  # noqa: B008 - frozen
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"unknown render_mode {render_mode!r}; valid: None, "
                f"{', '.join(map(repr, self.metadata['render_modes']))}"
            )
        if not isinstance(config, EnvConfig):
            raise ConfigError(f"config must be an EnvConfig, got {type(config).__name__}")
        self.render_mode = render_mode
        self.nav = NavEnv(load_scene(Path(scene), robot=config.robot), config)
        (x0, y0), (x1, y1) = self.nav.navmap.bounds
        low, high = np.array([x0, y0], np.float32), np.array([x1, y1], np.float32)
        robot = config.robot
        views = (4, robot.height, robot.width)
        obs: dict[str, spaces.Space[Any]] = {
            "rgb": spaces.Box(0, 255, (*views, 3), np.uint8),
            "pose": spaces.Box(
                np.array([x0, y0, -math.pi], np.float32),
                np.array([x1, y1, math.pi], np.float32),
                dtype=np.float32,
            ),
        }
        if robot.depth:
            obs["depth"] = spaces.Box(0.0, self.nav.rig.far, views, np.float32)
        self.observation_space = spaces.Dict(obs)
        self._waypoints = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Dict({"stop": spaces.Discrete(2), "waypoint": self._waypoints})
        self._last: Observation | None = None
        self._closed = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        """A start at ``options["pose"]``, else a uniformly drawn navigable pose; all
        randomness comes from ``self.np_random`` (seeded here by ``seed``)."""
        super().reset(seed=seed)
        self.nav.np_random = self.np_random
        opts = dict(options or {})
        if "pose" in opts:
            opts["pose"] = as_pose(opts["pose"])
        observation, info = self.nav.reset(options=opts)
        self._last = observation
        return self._observe(observation), info

    def step(self, action: Mapping[str, Any]) -> tuple[Obs, float, bool, bool, dict[str, Any]]:
        """Drive to ``action["waypoint"]`` or, with ``action["stop"] == 1``, stop."""
        observation, reward, terminated, truncated, info = self.nav.step(self._nav_action(action))
        self._last = observation
        return self._observe(observation), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """(H, 4 W, 3) uint8, the last observation's views left to right; None without
        ``render_mode="rgb_array"`` or before the first reset."""
        if self.render_mode != "rgb_array" or self._last is None:
            return None
        return np.concatenate(list(self._last.views.rgb), axis=1)

    def close(self) -> None:
        """Free the renderers (safe to call twice)."""
        if not self._closed:
            self.nav.close()
            self._closed = True

    def _observe(self, observation: Observation) -> Obs:
        pose = observation.pose
        out = {
            "rgb": observation.views.rgb,
            "pose": np.array([pose.x, pose.y, wrap_angle(pose.yaw)], dtype=np.float32),
        }
        if observation.views.depth is not None:
            out["depth"] = observation.views.depth
        return out

    def _nav_action(self, action: Mapping[str, Any]) -> Action:
        if not isinstance(action, Mapping) or set(action) != {"stop", "waypoint"}:
            raise ControlError(
                f"action must be a dict with keys 'stop' (0 or 1) and 'waypoint' ((2,) metres), "
                f"got {action!r}"
            )
        stop = action["stop"]
        if isinstance(stop, bool) or not isinstance(stop, int | np.integer) or stop not in (0, 1):
            raise ControlError(f"action['stop'] must be 0 or 1, got {stop!r}")
        if stop == 1:
            return STOP
        xy = np.asarray(action["waypoint"], dtype=np.float64)
        box = self._waypoints
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ControlError(f"action['waypoint'] must be (x, y) metres, got {xy!r}")
        if np.any(xy < box.low) or np.any(xy > box.high):
            raise ControlError(
                f"action['waypoint'] ({xy[0]:.3f}, {xy[1]:.3f}) is outside the scene bounds "
                f"x [{box.low[0]:.2f}, {box.high[0]:.2f}], y [{box.low[1]:.2f}, "
                f"{box.high[1]:.2f}] m"
            )
        return Waypoint(float(xy[0]), float(xy[1]))


class ApartmentEnv(SceneEnv):
    """A generated apartment (``ApartmentConfig(seed, style, appearance)``) as a
    :class:`SceneEnv`. directory: where it is written; None: a temporary directory removed
    by :meth:`close`. A directory that holds a scene already is loaded, and must be the
    same apartment (its scene.json name)."""

    def __init__(
        self,
        seed: int = 0,
        style: str = "A",
        appearance: str = "style",
        directory: str | Path | None = None,
        config: EnvConfig = EnvConfig(),  # noqa: B008 - frozen
        render_mode: str | None = None,
    ) -> None:
        self.apartment = ApartmentConfig(seed=seed, style=style, appearance=appearance)
        self._temporary = directory is None
        if directory is None:
            out = Path(tempfile.mkdtemp(prefix="clipnav_apartment_"))
        else:
            out = Path(directory)
        try:
            if (out / "scene.json").is_file():
                name = load_meta(out).name
                if name != self.apartment.name:
                    raise SceneError(
                        f"{out} holds {name!r}, not {self.apartment.name!r}; pass another "
                        "directory (or none, for a temporary one)"
                    )
            else:
                generate_apartment(self.apartment, out)
            super().__init__(out, config, render_mode)
        except BaseException:
            if self._temporary:
                shutil.rmtree(out, ignore_errors=True)
            raise
        self.directory = out

    def close(self) -> None:
        """Free the renderers and remove a temporary apartment directory."""
        super().close()
        if self._temporary:
            shutil.rmtree(self.directory, ignore_errors=True)


def as_pose(value: object) -> Pose2D:
    """A Pose2D from a Pose2D or an (x, y, yaw) sequence (metres, metres, radians)."""
    if isinstance(value, Pose2D):
        return value
    if isinstance(value, Sequence | np.ndarray) and len(value) == 3:
        try:
            return Pose2D(*(float(v) for v in value))
        except (TypeError, ValueError):
            pass
    raise ConfigError(
        f'options["pose"] must be a Pose2D or (x, y, yaw) metres/radians, got {value!r}'
    )


def register_envs() -> tuple[str, ...]:
    """Register ``clipnav/Apartment-v0`` and ``clipnav/Scene-v0`` with Gymnasium (again a
    no-op) and return their ids. NavEnv truncates episodes itself, so no TimeLimit."""
    entry = {APARTMENT_ID: "ApartmentEnv", SCENE_ID: "SceneEnv"}
    for env_id in ENV_IDS:
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=f"{__name__}:{entry[env_id]}")
    return ENV_IDS
