"""Per-object activity thresholds.

A grounder's activity scores are not equally high for every object: a learned grounder's
F0.5-best stop thresholds run from about 0.9 to 0.999 for most objects, and near 0.5 for
one it tells apart easily (the TV; the README lists the default grounder's). One threshold
for all is a compromise, so a grounder
run also stores a threshold per object category (``clipnav grounding-calibrate`` writes
them to ``RUN/thresholds.json``) and ``--object-thresholds`` uses them: an activity stops
at the threshold of the object it names, any other at the single ``ac_threshold``. On the
benchmark they helped the navigators that approach a target and not the paper-rule ones
(README), so they are opt-in.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

_WORD = re.compile(r"[a-z]+")


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def _matches(words: list[str], name: list[str]) -> bool:
    """``words`` equal ``name``, the last word also as a plural ("cushions")."""
    *head, last = name
    return words[:-1] == head and words[-1] in (last, last + "s", last + "es")


def named_object(phrase: str, names: Iterable[str]) -> str | None:
    """The name in ``names`` that ``phrase`` mentions as whole words: the longest, then
    the earliest ("hang a towel on the towel rack" -> "towel rack", "turn off the lamp
    beside the sofa" -> "lamp"); None when it mentions none."""
    words = _words(phrase)
    best: tuple[tuple[int, int], str] | None = None
    for name in names:
        parts = _words(name)
        if not parts:
            continue
        for i in range(len(words) - len(parts) + 1):
            if _matches(words[i : i + len(parts)], parts):
                key = (-len(parts), i)
                if best is None or key < best[0]:
                    best = (key, name)
                break
    return None if best is None else best[1]


def activity_threshold(
    phrase: str, default: float, per_object: Iterable[tuple[str, float]] = ()
) -> float:
    """The stop threshold of activity ``phrase``: its object's in ``per_object``
    ((name, threshold) pairs), else ``default``."""
    table = dict(per_object)
    name = named_object(phrase, table)
    return default if name is None else table[name]
