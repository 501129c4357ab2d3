"""A value map per phrase: every view's grounding score, spread over the cells it shows.

VLFM (Yokoyama et al., "VLFM: Vision-Language Frontier Maps for Zero-Shot Semantic
Navigation", ICRA 2024), on the navmap grid: a view scoring ``s`` for a phrase writes
``s`` into each cell of its footprint (:mod:`navigator.mapping.coverage`) with that cell's
confidence ``c`` (highest at the image centre). A cell seen again fuses old and new by
confidence,

    v <- (c_old * v_old + c * s) / (c_old + c),   c_old <- (c_old^2 + c^2) / (c_old + c),

so a look straight at a cell outweighs a glance at the edge of an image, and an old
confident value is not overwritten by a weak one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from clipnav.navigator.mapping.coverage import Footprint
from clipnav.sim.errors import ConfigError


class ValueMap:
    """(n_phrases, H, W) values in [0, 1] and confidences; phrase order fixed at creation."""

    def __init__(self, shape: tuple[int, int], phrases: Sequence[str]) -> None:
        if not phrases:
            raise ConfigError("a value map needs at least one phrase")
        self.phrases = tuple(phrases)
        self.shape = shape
        self.value = np.zeros((len(self.phrases), *shape), dtype=np.float64)
        self.confidence = np.zeros((len(self.phrases), *shape), dtype=np.float64)

    def index(self, phrase: str) -> int:
        if phrase not in self.phrases:
            raise ConfigError(f"phrase {phrase!r} has no value map; maps: {list(self.phrases)}")
        return self.phrases.index(phrase)

    def update(self, prints: Sequence[Footprint], scores: np.ndarray) -> None:
        """Fuse ``scores`` (n_views, n_phrases) in [0, 1] over the views' footprints."""
        if scores.shape != (len(prints), len(self.phrases)):
            raise ConfigError(
                f"scores must be (n_views={len(prints)}, n_phrases={len(self.phrases)}), "
                f"got {scores.shape}"
            )
        value = self.value.reshape(len(self.phrases), -1)
        conf = self.confidence.reshape(len(self.phrases), -1)
        for v, fp in enumerate(prints):
            c_new = fp.confidence[None, :]  # (1, C)
            c_old = conf[:, fp.cells]  # (P, C)
            total = c_old + c_new
            safe = np.where(total > 0, total, 1.0)
            fused = (c_old * value[:, fp.cells] + c_new * scores[v][:, None]) / safe
            value[:, fp.cells] = np.where(total > 0, fused, value[:, fp.cells])
            conf[:, fp.cells] = np.where(total > 0, (c_old**2 + c_new**2) / safe, 0.0)

    def of(self, phrase: str) -> np.ndarray:
        """(H, W) values of one phrase (a view of the map, not a copy)."""
        return self.value[self.index(phrase)]
