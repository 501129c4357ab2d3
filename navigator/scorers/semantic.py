"""Semantic oracle: grounding read from the segmentation render and scene.json. Not CLIP.

This scorer knows which geom every pixel shows and what that geom is (an object's category
and colours, a room's type and name), so it grounds phrases perfectly as far as words allow.
It is an upper bound on grounding, for ablations ("how well would CLIP-Nav do with a
perfect grounder?"), and must be reported as ``semantic-oracle``, never as a CLIP result.

Score: ``share / (share + reference_share)`` with ``share`` the fraction of the view's
pixels on matching geoms (see :mod:`navigator.scorers.base` for why this form).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from clipnav.navigator.scorers.base import GroundingScorer, ScorerError, check_phrases
from clipnav.sim.errors import ConfigError
from clipnav.sim.types import Views

if TYPE_CHECKING:  # sim.scene imports mujoco (after sim.gl.configure())
    from clipnav.sim.scene import Scene

COLOR_WORDS: frozenset[str] = frozenset(
    [
        "red",
        "orange",
        "yellow",
        "green",
        "blue",
        "purple",
        "violet",
        "pink",
        "brown",
        "black",
        "white",
        "grey",
        "gray",
        "beige",
        "cream",
        "silver",
        "gold",
        "golden",
        "tan",
        "navy",
        "teal",
        "turquoise",
        "maroon",
        "ivory",
    ]
)
_COLOR_SYNONYMS = {"grey": "gray", "golden": "gold", "violet": "purple"}
DEFAULT_REFERENCE_SHARE = 0.05


def _singular(word: str) -> str:
    """Crude singular: towels -> towel, boxes -> box, shelves stay (both sides use this)."""
    if len(word) > 3 and word.endswith("ies"):
        return word[:-3] + "y"
    if len(word) > 3 and word.endswith(("sses", "xes", "ches", "shes")):
        return word[:-2]
    if len(word) > 2 and word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def words_of(text: str) -> tuple[str, ...]:
    """Lower-case whole words, singular."""
    return tuple(_singular(w) for w in re.findall(r"[a-z0-9]+", text.lower()))


def _colors(words: Iterable[str], vocabulary: frozenset[str] | None) -> set[str]:
    """The colour words among ``words`` (all of them when no vocabulary), synonyms merged."""
    return {_COLOR_SYNONYMS.get(w, w) for w in words if vocabulary is None or w in vocabulary}


@dataclass(frozen=True)
class GeomLabel:
    """What a geom shows. names: e.g. ("towel rack",) or ("bedroom", "bedroom 2");
    colors: the object's colour words (empty for rooms)."""

    names: tuple[str, ...]
    colors: tuple[str, ...] = ()


class SemanticScorer(GroundingScorer):
    """Ground-truth grounding from a segmentation render (an oracle, not CLIP).

    A phrase matches a geom when one of the geom's label names occurs in the phrase as whole
    words (singular/plural alike) and, if colour words come right before that name and the
    object has colours, they share one ("the blue towel" does not match a red towel). When
    names overlap, the longest wins: "towel rack" in a phrase does not also match "towel".
    """

    name = "semantic-oracle"
    is_oracle = True
    needs_segmentation = True

    def __init__(
        self,
        labels: Mapping[int, GeomLabel],
        n_geoms: int,
        reference_share: float = DEFAULT_REFERENCE_SHARE,
        color_words: Iterable[str] = COLOR_WORDS,
    ) -> None:
        if not 0.0 < reference_share <= 1.0:
            raise ConfigError(f"reference_share must be in (0, 1], got {reference_share!r}")
        bad = [g for g in labels if not 0 <= g < n_geoms]
        if bad:
            raise ConfigError(f"geom ids {bad} are outside [0, {n_geoms})")
        self.labels = dict(labels)
        self.n_geoms = n_geoms
        self.reference_share = float(reference_share)
        colors = {c for label in self.labels.values() for c in label.colors}
        self.color_words = frozenset(words_of(" ".join([*color_words, *colors])))
        self.color_words |= {_COLOR_SYNONYMS.get(c, c) for c in self.color_words}
        self._names = sorted(
            {words_of(n) for label in self.labels.values() for n in label.names}, key=len
        )
        self._match_cache: dict[str, np.ndarray] = {}

    @classmethod
    def from_scene(
        cls, scene: Scene, reference_share: float = DEFAULT_REFERENCE_SHARE
    ) -> SemanticScorer:
        """Labels from scene.json through geom names (``obj_17/frame`` -> object obj_17).

        Objects: their category and colours. Every geom of a room (``room_3/floor``,
        ``room_3/ceiling``): the room's type and name. Walls, doors, windows and the robot
        get no label.
        """
        objects = {o.id: o for o in scene.meta.objects}
        rooms = {r.id: r for r in scene.meta.rooms}
        labels: dict[int, GeomLabel] = {}
        for geom_id in range(scene.model.ngeom):
            prefix = scene.label_of_geom(geom_id)
            if prefix in objects:
                obj = objects[prefix]
                labels[geom_id] = GeomLabel(names=(obj.category,), colors=tuple(obj.colors))
            elif prefix in rooms:
                room = rooms[prefix]
                labels[geom_id] = GeomLabel(names=tuple(dict.fromkeys((room.type, room.name))))
        return cls(labels, scene.model.ngeom, reference_share=reference_share)

    def mentions(self, phrase: str) -> list[tuple[tuple[str, ...], frozenset[str]]]:
        """The label names the phrase mentions, each with the colour words just before it.

        Longest match wins ("towel rack" is not also "towel"). Colours bind to the name they
        precede: "the red towel on the towel rack" -> [(towel, {red}), (towel rack, {})].
        """
        words = words_of(phrase)
        spans = [
            (i, i + len(n), n)
            for n in self._names
            for i in range(len(words) - len(n) + 1)
            if words[i : i + len(n)] == n
        ]
        out = []
        for start, end, name in spans:
            if any(o[0] <= start and end <= o[1] and o[1] - o[0] > end - start for o in spans):
                continue
            j = start
            while j > 0 and (words[j - 1] in self.color_words or words[j - 1] == "and"):
                j -= 1
            out.append((name, frozenset(_colors(words[j:start], self.color_words))))
        return out

    def matches(self, phrase: str) -> np.ndarray:
        """(n_geoms + 1,) bool: entry ``g + 1`` is True when geom ``g`` matches (0: background)."""
        cached = self._match_cache.get(phrase)
        if cached is not None:
            return cached
        mentions = self.mentions(phrase)
        table = np.zeros(self.n_geoms + 1, dtype=bool)
        for geom_id, label in self.labels.items():
            names = {words_of(n) for n in label.names}
            colors = _colors(words_of(" ".join(label.colors)), None)
            table[geom_id + 1] = any(
                name in names and (not wanted or not colors or bool(wanted & colors))
                for name, wanted in mentions
            )
        self._match_cache[phrase] = table
        return table

    def shares(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        """(n_views, n_phrases) fraction of each view's pixels on geoms the phrase matches."""
        phrases = check_phrases(phrases)
        seg = self._segmentation(views)
        n_views, h, w = seg.shape
        # [n_views, n_geoms + 1] pixel counts per geom, background in column 0
        counts = np.stack(
            [np.bincount(v.ravel() + 1, minlength=self.n_geoms + 1) for v in seg]
        ).astype(np.float64)
        lut = np.stack([self.matches(p) for p in phrases], axis=1).astype(np.float64)
        return counts @ lut / float(h * w)  # [n_views, n_phrases]

    def _segmentation(self, views: Views) -> np.ndarray:
        """``views.segmentation`` checked to be (n_views, H, W) int ids of this scene."""
        seg = views.segmentation
        if seg is None:
            raise ScorerError(
                "the semantic oracle needs views.segmentation; render with "
                "RobotConfig(segmentation=True) or CameraRig.render(data, segmentation=True)"
            )
        if (
            not isinstance(seg, np.ndarray)
            or seg.ndim != 3
            or not np.issubdtype(seg.dtype, np.integer)
        ):
            raise ScorerError(
                f"views.segmentation must be (n_views, H, W) int, got {getattr(seg, 'shape', seg)}"
            )
        if seg.size and (seg.min() < -1 or seg.max() >= self.n_geoms):
            raise ScorerError(
                f"segmentation holds geom ids in [{seg.min()}, {seg.max()}] but the scene has "
                f"{self.n_geoms} geoms (-1 is background); is it from another scene?"
            )
        return seg

    def pixel_mask(self, views: Views, phrase: str) -> np.ndarray:
        """(n_views, H, W) bool: pixels on geoms that ``phrase`` matches."""
        return self.matches(phrase)[self._segmentation(views) + 1]

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        """(n_views, n_phrases) float64 in [0, 1): ``share / (share + reference_share)``."""
        share = self.shares(views, phrases)
        return share / (share + self.reference_share)
