"""The random walk: the baseline navigator, which reads neither the instruction nor its hints."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from clipnav.navigator.base import Decision, NavContext, Requirements, decision
from clipnav.navigator.mapping.waypoints import WaypointChooser, WaypointConfig
from clipnav.navigator.policies.base import NOT_RESET, NavmapCache
from clipnav.sim.errors import ConfigError
from clipnav.sim.types import STOP, Action, Observation, Waypoint


@dataclass(frozen=True)
class RandomWalkConfig:
    """steps: waypoints before STOP (the paper used 8, REVERIE's longest path)."""

    steps: int = 8
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)

    def __post_init__(self) -> None:
        if self.steps < 0:
            raise ConfigError(f"steps must be >= 0, got {self.steps}")


class RandomWalk:
    """A random navigable waypoint per step for a fixed budget, then STOP; it reads neither
    the instruction nor its hints (the baseline)."""

    name = "random"
    needs_segmentation = False
    needs_depth = False

    def __init__(self, config: RandomWalkConfig = RandomWalkConfig()) -> None:
        self.config = config
        self._choosers = NavmapCache(lambda navmap: WaypointChooser(navmap, config.waypoints))
        self._chooser: WaypointChooser | None = None

    @classmethod
    def requirements(cls, config: RandomWalkConfig, threads: int | None = None) -> Requirements:
        """Neither depth nor segmentation (it scores nothing); ``threads``: None, 1."""
        return Requirements(
            depth=cls.needs_depth, segmentation=cls.needs_segmentation, threads=threads or 1
        )

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name, **asdict(self.config)}

    def reset(self, instruction: str, context: NavContext) -> None:
        self._chooser = self._choosers.get(context.navmap)
        self._rng = context.rng
        self._step = 0

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        if self._chooser is None:
            raise RuntimeError(NOT_RESET)
        step = self._step
        self._step += 1
        if step >= self.config.steps:
            return STOP, decision(step, "stop", obs.pose, stop_reason="budget")
        wp = self._chooser.random(obs.pose, self._rng)
        if wp is None:
            return STOP, decision(step, "stop", obs.pose, stop_reason="no_waypoint")
        return Waypoint(*wp), decision(step, "waypoint", obs.pose, waypoint=wp)
