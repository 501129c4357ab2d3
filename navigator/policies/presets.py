"""Named presets of CLIP-Nav and Seq CLIP-Nav: the paper's rules, or the continuous-space
options that measured best.

- ``paper`` (the default): the paper's rules; every option off, activity threshold 0.6.
- ``continuous``: approach before stop, exploration memory, confirm the landmark of a
  nearness relation, count ordinals, and for Seq CLIP-Nav backtrack to the last anchor
  (:mod:`navigator.policies.clip_nav`), at activity threshold ``CONTINUOUS_AC_THRESHOLD`` unless one
  is given (a flag, or a grounder run's calibrated one). These measured best on the
  development apartments and the benchmark with the semantic oracle (docs/NAVIGATION.md).

A preset turns options on; flags given beside it turn more on, and an explicit threshold
wins over the preset's.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal, get_args

from clipnav.navigator.policies.clip_nav_config import PAPER_AC_THRESHOLD, ClipNavConfig
from clipnav.sim.errors import ConfigError

Preset = Literal["paper", "continuous"]
PRESETS: tuple[str, ...] = get_args(Preset)
CONTINUOUS_AC_THRESHOLD = 0.1
"""The continuous preset's activity threshold when none is given (it approaches before it
stops, so a faint sighting is enough to head for)."""


def apply_preset(config: ClipNavConfig, preset: str) -> ClipNavConfig:
    """``config`` with ``preset``'s options on and its activity threshold where none is
    given (``config.sequence`` says whether it is Seq CLIP-Nav)."""
    if preset == "paper":
        return config.with_ac_default(PAPER_AC_THRESHOLD)
    if preset == "continuous":
        c = config.continuous
        on = replace(
            c,
            approach=True,
            memory=True,
            confirm_landmark=True,
            rank_ordinals=True,
            backtrack_to_anchor=c.backtrack_to_anchor or config.sequence,
        )
        return replace(config, continuous=on).with_ac_default(CONTINUOUS_AC_THRESHOLD)
    raise ConfigError(f"unknown preset {preset!r}; choose from {PRESETS}")
