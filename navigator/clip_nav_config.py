"""The configuration of CLIP-Nav and Seq CLIP-Nav (:mod:`navigator.policies`): every
threshold, window, budget and continuous-space option, checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from clipnav.navigator.instructions import BREAKDOWN_METHODS, BreakdownMethod
from clipnav.navigator.projection import CameraModel
from clipnav.navigator.thresholds import activity_threshold
from clipnav.navigator.waypoints import WaypointConfig
from clipnav.sim.errors import ConfigError

PAPER_AC_THRESHOLD = 0.6
"""CLIP-Nav's activity threshold when none is given (the paper's rules)."""


@dataclass(frozen=True)
class ClipNavConfig:
    """Every threshold, window and budget of CLIP-Nav and Seq CLIP-Nav.

    kgs_threshold / ac_threshold / stop_threshold: normalised scores in [0, 1].
    max_steps: decisions before a forced STOP. breakdown: keyphrase method.
    max_words: keyphrase length limit (long phrases hurt CLIP).
    sequence: enable Seq CLIP-Nav backtracking with sgs_window (n), sgs_threshold,
    backtrack_nodes (k) and max_backtracks. follow_hints: try the view a turn or
    straight hint names first (see the module docstring).
    approach / memory: the continuous-space options of the module docstring, with
    approach_distance (metres), tie_margin (score) and gain_radius (metres).
    """

    kgs_threshold: float = 0.6
    ac_threshold: float | None = None
    """activity threshold; default: the navigator's own (CLIP-Nav and Seq CLIP-Nav the
    paper's 0.6, the value map 0.1), or a grounder run's calibrated one"""
    ac_thresholds: tuple[tuple[str, float], ...] = ()
    """per-object activity thresholds, (object name, threshold): an activity naming one of
    them stops at its threshold, any other at ac_threshold (navigator/thresholds.py; a
    grounder run stores them: --object-thresholds)"""
    max_steps: int = 20
    """decision budget"""
    breakdown: BreakdownMethod = "steps"
    """keyphrase method (llm: CLIPNAV_LLM_BASE_URL, CLIPNAV_LLM_MODEL, CLIPNAV_LLM_API_KEY)"""
    max_words: int = 6
    """keyphrase word limit"""
    stop_after_last_keyphrase: bool = True
    sequence: bool = False
    sgs_window: int = 3
    """Seq: n nodes in the SGS"""
    sgs_threshold: float = 0.25
    backtrack_nodes: int = 2
    """Seq: k"""
    max_backtracks: int = 3
    backtrack_to_anchor: bool = False
    """Seq: backtrack to where the last keyphrase was grounded once its SGS is lost
    (navigator/anchor.py) instead of the paper's rule"""
    approach: bool = False
    """drive toward the grounded activity before STOP (needs depth)"""
    approach_distance: float = 1.0
    """approach: stop within this many metres of the target's seen points"""
    verify: bool = False
    """approach: on arrival stop only when the target's activity evidence, fused over
    views, crops and decisions, reaches --stop-threshold (navigator/verify.py); else look
    on (the value map always does: --confirm)"""
    stop_threshold: float = 0.2
    """fused activity evidence needed to stop at a reached target (verify, value map);
    default: the semantic oracle's (calibrated: docs/NAVIGATION.md), or a grounder run's"""
    memory: bool = False
    """exploration memory: prefer waypoints that open unexplored space (needs depth)"""
    confirm_landmark: bool = False
    """an activity "X beside Y" is grounded only where X and Y both are"""
    rank_ordinals: bool = False
    """CLIP-Nav: "the second bedroom" counts only at the second-nearest bedroom seen (the
    value map always does; --no-count-ordinals there)"""
    tie_margin: float = 0.05
    gain_radius: float = 1.5
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    follow_hints: bool = True
    """ignore the turn and straight hints (by default CLIP-Nav tries the view they name first)"""
    camera: CameraModel = field(default_factory=CameraModel)

    def activity_threshold(self, phrase: str) -> float:
        """The stop threshold of activity ``phrase`` (its object's, else ac_threshold,
        else the paper's)."""
        default = PAPER_AC_THRESHOLD if self.ac_threshold is None else self.ac_threshold
        return activity_threshold(phrase, default, self.ac_thresholds)

    def with_ac_default(self, value: float) -> ClipNavConfig:
        """This config with ``ac_threshold`` ``value`` where it is None (a navigator's
        own default)."""
        return self if self.ac_threshold is not None else replace(self, ac_threshold=value)

    def __post_init__(self) -> None:
        for name in ("kgs_threshold", "ac_threshold", "sgs_threshold", "stop_threshold"):
            v = getattr(self, name)
            if v is not None and not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1] (scores are normalised), got {v}")
        for obj, v in self.ac_thresholds:
            if not obj.strip() or not 0.0 <= v <= 1.0:
                raise ConfigError(
                    f"ac_thresholds needs an object name and a threshold in [0, 1], "
                    f"got ({obj!r}, {v})"
                )
        if self.breakdown not in BREAKDOWN_METHODS:
            raise ConfigError(
                f"breakdown must be one of {BREAKDOWN_METHODS}, got {self.breakdown!r}"
            )
        if self.max_steps < 1 or self.max_words < 1:
            raise ConfigError("max_steps and max_words must be >= 1")
        if self.sgs_window < 1 or self.backtrack_nodes < 1 or self.max_backtracks < 0:
            raise ConfigError("need sgs_window >= 1, backtrack_nodes >= 1, max_backtracks >= 0")
        if self.approach_distance <= 0 or self.gain_radius <= 0 or self.tie_margin < 0:
            raise ConfigError(
                "need approach_distance > 0, gain_radius > 0 (metres) and tie_margin >= 0, "
                f"got {self.approach_distance}, {self.gain_radius}, {self.tie_margin}"
            )
