"""The configuration of the value-map navigator (:mod:`navigator.policies.value_map`): what it
adds to CLIP-Nav's thresholds, budget and breakdown, checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass

from clipnav.sim.errors import ConfigError


@dataclass(frozen=True)
class ValueMapConfig:
    """What the value-map navigator adds to CLIP-Nav's thresholds, budget and breakdown
    (those come from its :class:`~navigator.policies.clip_nav_config.ClipNavConfig`)."""

    step: float = 2.5
    """value-map: longest waypoint, metres"""
    distance_weight: float = 0.02
    """value-map: frontier utility lost per metre of path"""
    gain_weight: float = 0.005
    """value-map: frontier utility per square metre of unexplored space behind it"""
    max_gain: float = 40.0
    """value-map: unexplored square metres counted at most per frontier"""
    context_weight: float = 0.5
    """value-map: weight of earlier keyphrases' values while a later one guides"""
    context_gate: float = 0.3
    """value-map: a target counts only where the last keyphrase's value near it or near
    the robot (context_radius) reaches this (0: off; tells instances in other rooms apart)"""
    overshoot: float = 0.0
    """value-map: metres to drive past the chosen frontier into unseen space (default 0:
    to the frontier)"""
    context_radius: float = 1.0
    """value-map: metres around the target's points and the robot that context_gate reads"""
    retarget_radius: float = 1.5
    """value-map: while approaching, a new grounding replaces the target only within this
    many metres of it"""
    confirm_ratio: float = 0.9
    """value-map: on arrival the target is confirmed at this fraction of --ac-threshold
    (detect strictly, confirm a little looser; 1: as strict)"""
    count_ordinals: bool = True
    """value-map: ignore ordinals (by default "the second bedroom" counts only at the bedroom
    second nearest the start among those seen)"""
    value_radius: float = 0.3
    min_frontier: int = 8
    visited_radius: float = 1.0
    stride: int = 4

    def __post_init__(self) -> None:
        if not 0.0 < self.confirm_ratio <= 1.0:
            raise ConfigError(f"confirm_ratio must be in (0, 1], got {self.confirm_ratio}")
        if not 0.0 <= self.context_gate <= 1.0:
            raise ConfigError(f"context_gate must be in [0, 1], got {self.context_gate}")
        if self.min_frontier < 1 or self.stride < 1:
            raise ConfigError(
                f"min_frontier and stride must be >= 1, got {self.min_frontier}, {self.stride}"
            )
        for name in ("step", "value_radius", "max_gain", "context_radius", "retarget_radius"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "distance_weight",
            "gain_weight",
            "context_weight",
            "visited_radius",
            "overshoot",
        ):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
