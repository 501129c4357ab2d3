"""Grounding scorers behind one interface: CLIP (open_clip) and the semantic oracle.

``navigator.scorers.clip`` imports torch and open_clip; it is loaded only when one of its
names is used, so oracle-only runs stay light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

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

_CLIP_NAMES = ("CacheStats", "ClipConfig", "ClipModelError", "ClipScorer", "ClipWeightsError")

__all__ = [
    "CacheStats",
    "ClipConfig",
    "ClipModelError",
    "ClipScorer",
    "ClipWeightsError",
    "GeomLabel",
    "GroundingScorer",
    "ScorerError",
    "SemanticScorer",
    "check_phrases",
    "check_rgb",
]


def __getattr__(name: str) -> Any:
    if name in _CLIP_NAMES:
        from clipnav.navigator.scorers import clip

        return getattr(clip, name)
    raise AttributeError(f"module 'clipnav.navigator.scorers' has no attribute {name!r}")
