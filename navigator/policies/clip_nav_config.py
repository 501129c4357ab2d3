"""The configuration of CLIP-Nav and Seq CLIP-Nav (:mod:`navigator.policies.clip_nav`): every
threshold, window and budget of the paper's method, and the continuous-space options
beyond it (:class:`ContinuousConfig`, nested), checked when it is made.

Results files and their fingerprint hold the flat form (:meth:`ClipNavConfig.flat`): the
nested options' fields in their place among the others, as before they were nested, so
results written then still resume.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from clipnav.navigator.instructions import BREAKDOWN_METHODS, BreakdownMethod
from clipnav.navigator.mapping.projection import CameraModel
from clipnav.navigator.mapping.waypoints import WaypointConfig
from clipnav.navigator.policies.thresholds import activity_threshold
from clipnav.sim.errors import ConfigError


@dataclass(frozen=True)
class ContinuousConfig:
    """The options beyond the paper, for continuous space; all off by default (the paper's
    method). See :mod:`navigator.policies.clip_nav`: approach with approach_distance
    (metres), memory with tie_margin (score) and gain_radius (metres), confirm_landmark,
    rank_ordinals, and Seq's backtrack_to_anchor."""

    # --help shows the next docstring as it was written (the module is policies/anchor.py)
    backtrack_to_anchor: bool = False
    """Seq: backtrack to where the last keyphrase was grounded once its SGS is lost
    (navigator/anchor.py) instead of the paper's rule"""
    approach: bool = False
    """drive toward the grounded activity before STOP (needs depth)"""
    approach_distance: float = 1.0
    """approach: stop within this many metres of the target's seen points"""
    memory: bool = False
    """exploration memory: prefer waypoints that open unexplored space (needs depth)"""
    confirm_landmark: bool = False
    """an activity "X beside Y" is grounded only where X and Y both are"""
    rank_ordinals: bool = False
    """CLIP-Nav: "the second bedroom" counts only at the second-nearest bedroom seen (the
    value map always does; --no-count-ordinals there)"""
    tie_margin: float = 0.05
    gain_radius: float = 1.5

    def __post_init__(self) -> None:
        if self.approach_distance <= 0 or self.gain_radius <= 0 or self.tie_margin < 0:
            raise ConfigError(
                "need approach_distance > 0, gain_radius > 0 (metres) and tie_margin >= 0, "
                f"got {self.approach_distance}, {self.gain_radius}, {self.tie_margin}"
            )

    @property
    def needs_depth(self) -> bool:
        """Approach, memory and ordinals read 3-D points from depth."""
        return self.approach or self.memory or self.rank_ordinals


@dataclass(frozen=True)
class ClipNavConfig:
    """Every threshold, window and budget of CLIP-Nav and Seq CLIP-Nav.

    kgs_threshold / ac_threshold: normalised scores in [0, 1].
    max_steps: decisions before a forced STOP. breakdown: keyphrase method.
    max_words: keyphrase length limit (long phrases hurt CLIP).
    sequence: enable Seq CLIP-Nav backtracking with sgs_window (n), sgs_threshold,
    backtrack_nodes (k) and max_backtracks. follow_hints: try the view a turn or
    straight hint names first (see the module docstring).
    continuous: the continuous-space options beyond the paper (:class:`ContinuousConfig`).
    """

    kgs_threshold: float = 0.6
    """score in [0, 1] at which a keyphrase counts as grounded (the next one becomes current)"""
    ac_threshold: float = 0.6
    """score in [0, 1] at which the activity counts as grounded (STOP)"""
    ac_thresholds: tuple[tuple[str, float], ...] = ()
    """per-object activity thresholds, (object name, threshold): an activity naming one of
    them stops at its threshold, any other at ac_threshold (navigator/policies/thresholds.py; a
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
    """Seq: backtrack when the SGS falls below this"""
    backtrack_nodes: int = 2
    """Seq: k"""
    max_backtracks: int = 3
    """Seq: backtracks per episode at most"""
    continuous: ContinuousConfig = field(default_factory=ContinuousConfig)
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    follow_hints: bool = True
    """ignore the turn and straight hints (by default CLIP-Nav tries the view they name first)"""
    camera: CameraModel = field(default_factory=CameraModel)

    def activity_threshold(self, phrase: str) -> float:
        """The stop threshold of activity ``phrase`` (its object's, else ac_threshold)."""
        return activity_threshold(phrase, self.ac_threshold, self.ac_thresholds)

    def flat(self) -> dict[str, Any]:
        """``asdict`` with the fields of ``continuous`` in its place, not nested: the form
        results files record (and fingerprint)."""
        out: dict[str, Any] = {}
        for name, value in asdict(self).items():
            if name == "continuous":
                out.update(value)
            else:
                out[name] = value
        return out

    def __post_init__(self) -> None:
        for name in ("kgs_threshold", "ac_threshold", "sgs_threshold"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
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
        if not isinstance(self.continuous, ContinuousConfig):
            raise ConfigError(
                f"continuous must be a ContinuousConfig, got {type(self.continuous).__name__}"
            )
