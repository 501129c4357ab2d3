"""The navigator interface: reset with an instruction, act on observations.

A navigator returns a waypoint to drive to, or STOP, together with a JSON-able record of
the decision (for results files and traces). It sees the robot's observation and the map
of navigable space (the continuous stand-in for the navigation graph of discrete VLN);
it never sees the goal.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.types import Action, Observation

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


@dataclass(frozen=True)
class Requirements:
    """What a navigator needs from the run before it exists (its policy class answers from
    its config): cameras rendering ``depth`` and ``segmentation``, and the torch CPU
    ``threads`` a worker process gives it."""

    depth: bool = False
    segmentation: bool = False
    threads: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.threads, int) or self.threads < 1:
            raise ConfigError(f"threads must be an int >= 1, got {self.threads!r}")


@dataclass
class NavContext:
    """What a navigator may use besides observations: the navigable map and its RNG."""

    navmap: NavMap
    rng: np.random.Generator


FIXED_KEYS: tuple[str, ...] = ("step", "action", "pose", "waypoint", "stop_reason", "control")
"""Keys of a decision record that are not the navigator's to set ("control" is the
controller's outcome, added by the runner)."""


class DecisionError(ClipNavError):
    """A navigator's decision data would overwrite a fixed key of the record."""


@dataclass
class Decision:
    """One decision's record; ``data`` holds navigator-specific fields (scores, SGS...),
    never a key of :data:`FIXED_KEYS` (DecisionError)."""

    step: int
    action: str  # "waypoint" | "stop" | "backtrack"
    pose: tuple[float, float, float]
    waypoint: tuple[float, float] | None = None
    stop_reason: str | None = None
    data: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_data(self.data)

    def to_json(self) -> dict[str, Any]:
        _check_data(self.data)
        out: dict[str, Any] = {
            "step": self.step,
            "action": self.action,
            "pose": list(self.pose),
            "waypoint": list(self.waypoint) if self.waypoint is not None else None,
            "stop_reason": self.stop_reason,
        }
        out.update(self.data)
        return out


def _check_data(data: dict[str, Any]) -> None:
    clash = sorted(set(data) & set(FIXED_KEYS))
    if clash:
        raise DecisionError(
            f"decision data may not set the record's fixed keys {clash} (fixed: "
            f"{list(FIXED_KEYS)}); give the navigator's fields other names"
        )


@dataclass(frozen=True)
class NavigatorMaps:
    """What a map-building navigator holds now, on the navmap grid (for traces).

    value: (H, W) float64 in [0, 1], the value that guides it; explored: (H, W) bool, the
    cells its cameras have seen; frontiers: (F, 2) metres; utilities: (F,) their utility.
    """

    value: np.ndarray
    explored: np.ndarray
    frontiers: np.ndarray
    utilities: np.ndarray

    def __post_init__(self) -> None:
        if self.value.shape != self.explored.shape or self.value.ndim != 2:
            raise ValueError(
                f"value {self.value.shape} and explored {self.explored.shape} must be one (H, W)"
            )
        if self.frontiers.shape != (len(self.utilities), 2):
            raise ValueError(
                f"frontiers must be (F, 2) with F = {len(self.utilities)} utilities, "
                f"got {self.frontiers.shape}"
            )


class Navigator(Protocol):
    """What every policy implements."""

    name: str

    def config_dict(self) -> dict[str, Any]:
        """The full configuration, JSON-able (goes into results files)."""
        ...

    def reset(self, instruction: str, context: NavContext) -> None: ...

    def act(self, obs: Observation) -> tuple[Action, Decision]: ...

    @property
    def needs_segmentation(self) -> bool:
        """Whether the cameras must render segmentation (its scorer reads it)."""
        ...

    @property
    def needs_depth(self) -> bool:
        """Whether the cameras must render depth."""
        ...


def decision(
    step: int,
    action: str,
    pose: Any,
    waypoint: tuple[float, float] | None = None,
    stop_reason: str | None = None,
    data: dict[str, Any] | None = None,
) -> Decision:
    """The record of one decision at ``pose`` (a Pose2D: x, y metres, yaw radians)."""
    return Decision(
        step=step,
        action=action,
        pose=(float(pose.x), float(pose.y), float(pose.yaw)),
        waypoint=waypoint,
        stop_reason=stop_reason,
        data=dict(data or {}),
    )
