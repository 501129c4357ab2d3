"""The grounding-scorer interface and the one normalisation every scorer follows.

A grounding scorer says, for each of the robot's views and each keyphrase, how strongly the
view shows what the phrase describes: an ``(n_views, n_phrases)`` float64 array in [0, 1].

Normalisation: every score is a two-way odds ratio against a reference,

    g = odds / (1 + odds) = sigmoid(log odds),

so that g = 0.5 always means "as much evidence for the phrase as for the reference", g -> 1
"much more", g -> 0 "much less", and one threshold means the same for every scorer.

- CLIP (:mod:`navigator.scorers.clip`): the reference is a generic room. log odds =
  ``s * (cos(image, phrase) - cos(image, neutral))`` with ``s`` the model's learned logit
  scale and ``neutral`` the normalised mean embedding of neutral prompts ("a photo of a
  room", ...): the softmax CLIP was trained with, over the pair (phrase, neutral).
- Semantic oracle (:mod:`navigator.scorers.semantic`): the reference is a pixel share.
  odds = ``share / reference_share``, i.e. ``g = share / (share + reference_share)``, where
  ``share`` is the fraction of the view's pixels on geoms whose label the phrase names.
  Unlike ``min(1, share / reference_share)`` it never saturates, so the best view is still
  the one that shows the most of the target.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.types import Views


class ScorerError(ClipNavError):
    """A scorer was given input it cannot score (bad views, no phrases, no segmentation)."""


@runtime_checkable
class GroundingScorer(Protocol):
    """Scores how well each view grounds each phrase; see the module docstring.

    A scorer class subclasses it to get the default :meth:`begin_episode` (a no-op)."""

    name: str
    """E.g. ``"clip:ViT-B-32/laion2b_s34b_b79k"`` or ``"semantic-oracle"``; goes into reports."""
    is_oracle: bool
    """True for scorers that read ground truth (an upper bound, not a method)."""
    needs_segmentation: bool
    """True when ``views.segmentation`` must be rendered."""

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        """(n_views, n_phrases) float64 in [0, 1], views in ``CAMERA_NAMES`` order."""
        ...

    def begin_episode(self) -> None:
        """A new episode starts: drop what is kept per episode (CLIP's image cache);
        nothing by default."""
        return None


@runtime_checkable
class PixelGrounder(Protocol):
    """A scorer that can also say *which* pixels ground a phrase (the semantic oracle).
    Approach-before-stop drives toward those pixels; for other scorers it uses the centre
    of the best view."""

    def pixel_mask(self, views: Views, phrase: str) -> np.ndarray:
        """(n_views, H, W) bool: the pixels that show what ``phrase`` describes."""
        ...


def check_phrases(phrases: Sequence[str]) -> tuple[str, ...]:
    """The phrases as a tuple; raise :class:`ScorerError` on none or on a blank one."""
    if isinstance(phrases, str):
        raise ScorerError(f"phrases must be a sequence of str, not one str ({phrases!r})")
    out = tuple(phrases)
    if not out:
        raise ScorerError("no phrases to score; pass at least one keyphrase")
    for p in out:
        if not isinstance(p, str) or not p.strip():
            raise ScorerError(f"every phrase must be a non-empty str, got {p!r}")
    return out


def check_rgb(views: Views) -> np.ndarray:
    """``views.rgb`` checked to be (n_views, H, W, 3) uint8."""
    rgb = views.rgb
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 4 or rgb.shape[-1] != 3:
        shape = getattr(rgb, "shape", None)
        raise ScorerError(f"views.rgb must be (n_views, H, W, 3), got shape {shape}")
    if rgb.dtype != np.uint8:
        raise ScorerError(f"views.rgb must be uint8, got {rgb.dtype}")
    return rgb


def odds_to_score(log_odds: np.ndarray) -> np.ndarray:
    """sigmoid(log_odds) as float64, computed without overflow."""
    z = np.asarray(log_odds, dtype=np.float64)
    out = np.empty_like(z)
    pos = z >= 0
    out[pos] = 1.0 / (1.0 + np.exp(-z[pos]))
    ez = np.exp(z[~pos])
    out[~pos] = ez / (1.0 + ez)
    return out
