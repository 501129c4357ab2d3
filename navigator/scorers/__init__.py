"""Grounding scorers behind one interface: CLIP (open_clip) and the semantic oracle.

``navigator.scorers.clip`` imports torch and open_clip; it is loaded only when one of its
names is used, so oracle-only runs stay light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, get_args

from clipnav.navigator.scorers.base import GroundingScorer, ScorerError, check_phrases, check_rgb
from clipnav.navigator.scorers.semantic import GeomLabel, SemanticScorer

if TYPE_CHECKING:
    from clipnav.navigator.scorers.clip import (
        CacheStats,
        ClipConfig,
        ClipModelError,
        ClipScorer,
        ClipWeightsError,
    )

ScorerName = Literal["clip", "semantic"]
"""clip: a CLIP model (open_clip or a grounder trained here); semantic: the oracle."""
SCORERS: tuple[str, ...] = get_args(ScorerName)

_CLIP_NAMES = ("CacheStats", "ClipConfig", "ClipModelError", "ClipScorer", "ClipWeightsError")

__all__ = [
    "CacheStats",
    "ClipConfig",
    "ClipModelError",
    "ClipScorer",
    "ClipWeightsError",
    "GeomLabel",
    "SCORERS",
    "GroundingScorer",
    "ScorerError",
    "ScorerName",
    "SemanticScorer",
    "check_phrases",
    "check_rgb",
    "scorer_needs_segmentation",
]


def scorer_needs_segmentation(scorer: ScorerName) -> bool:
    """Whether the scorer named ``scorer`` reads ``views.segmentation``: its class's
    ``needs_segmentation`` (CLIP's class imports torch, so its answer, RGB only, is
    written here; a test checks that the two agree)."""
    if scorer not in SCORERS:
        raise ScorerError(f"unknown scorer {scorer!r}; choose from {SCORERS}")
    return SemanticScorer.needs_segmentation if scorer == "semantic" else False


def __getattr__(name: str) -> Any:
    if name in _CLIP_NAMES:
        from clipnav.navigator.scorers import clip

        return getattr(clip, name)
    raise AttributeError(f"module 'clipnav.navigator.scorers' has no attribute {name!r}")
