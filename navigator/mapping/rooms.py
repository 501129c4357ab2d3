"""Rooms from more than one view: a keyphrase advances on evidence fused over the cells
the robot has seen and over its decisions, not on one frame's score.

A room is a place, not a picture. The value map (:mod:`navigator.mapping.value_grid`) fuses every
view's score for a keyphrase over the navmap cells the view shows, by confidence, over all
decisions so far. A view's room evidence is the confidence-weighted mean of that fused
value over the view's own footprint (:mod:`navigator.mapping.coverage`),

    e_v = sum_c conf_v(c) V(c) / sum_c conf_v(c),

so a look into the kitchen reads what every earlier look at those floor cells said about
"the kitchen": one frame that scores it high from the hallway, or low from a corner of
the kitchen itself, is averaged with the others that saw the same cells. The keyphrase
advances when the best view's ``e_v`` reaches the keyphrase threshold on
``room_decisions`` decisions in a row (1: on the fused evidence alone).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from clipnav.navigator.mapping.coverage import Footprint
from clipnav.sim.errors import ConfigError


@dataclass(frozen=True)
class RoomConfig:
    """How keyphrases advance (see the module docstring)."""

    fuse_rooms: bool = False
    """value-map: advance a keyphrase on room evidence fused over the seen cells
    (navigator/mapping/rooms.py) instead of one frame's best score (off by default: with
    a learned grounder it lost recall and gained no precision, docs/NAVIGATION.md)"""
    room_decisions: int = 1
    """value-map: decisions in a row the keyphrase's evidence must reach --kgs-threshold"""

    def __post_init__(self) -> None:
        if self.room_decisions < 1:
            raise ConfigError(f"room_decisions must be >= 1, got {self.room_decisions}")


def view_evidence(value: np.ndarray, prints: Sequence[Footprint]) -> np.ndarray:
    """(n_views,) the confidence-weighted mean of ``value`` (H, W) over each footprint
    (0 for a footprint with no confident cell)."""
    flat = value.reshape(-1)
    out = np.zeros(len(prints), dtype=np.float64)
    for v, fp in enumerate(prints):
        total = float(fp.confidence.sum())
        if total > 0:
            out[v] = float(fp.confidence @ flat[fp.cells]) / total
    return out


class RoomEvidence:
    """Whether the current keyphrase advances, decision by decision (module docstring)."""

    def __init__(self, config: RoomConfig = RoomConfig()) -> None:  # noqa: B008 - frozen
        self.config = config
        self.streak = 0

    def observe(self, evidence: float, threshold: float) -> bool:
        """Add one decision's evidence; True while it has reached ``threshold`` on the
        last ``room_decisions`` decisions."""
        self.streak = self.streak + 1 if evidence >= threshold else 0
        return self.streak >= self.config.room_decisions

    def reset(self) -> None:
        """The keyphrase advanced: the next one starts its own streak."""
        self.streak = 0
