"""How well a breakdown keeps what the instruction says: the measures of the quality report.

For one :class:`~.breakdown.Breakdown`: the landmarks the NC names
(:func:`~.landmarks.find_landmarks`), those no keyphrase names ("lost"), whether the kept
ones come in the NC's order, and the artefacts of each keyphrase: a doubled determiner
("the the"), a dangling one ("go to the", "the of"), a bare relative clause ("that is",
"which"), a dangling preposition ("walk into") and more than ``max_words`` words.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from clipnav.navigator.instructions.breakdown import Breakdown
from clipnav.navigator.instructions.landmarks import find_landmarks, preserved
from clipnav.navigator.instructions.vocabulary import DETERMINERS

ARTEFACTS = (
    "doubled determiner",
    "dangling determiner",
    "bare relative clause",
    "dangling preposition",
    "too long",
)
_DET = "|".join(sorted(DETERMINERS))
_DOUBLED = re.compile(rf"\b(?:{_DET}) (?:{_DET})\b")
_DANGLING_DET = re.compile(
    rf"\b(?:{_DET})(?: (?:of|to|in|into|on|at|by|with|from|and|or))?$"
    rf"|\b(?:{_DET}) (?:of|to|into|on|at|by|with|from|and|or)\b"
)
_RELATIVE = re.compile(r"\b(?:which|who|that (?:is|are|has|have)|that's)\b")
_DANGLING_PREP = re.compile(
    r"\b(?:of|to|into|onto|in|on|at|by|with|from|through|past|towards?|near|between)$"
)


def artefacts(phrase: str, max_words: int) -> list[str]:
    """The artefacts of one keyphrase (names from ``ARTEFACTS``), in that order."""
    found = []
    if _DOUBLED.search(phrase):
        found.append("doubled determiner")
    if _DANGLING_DET.search(phrase):
        found.append("dangling determiner")
    if _RELATIVE.search(phrase):
        found.append("bare relative clause")
    if _DANGLING_PREP.search(phrase):
        found.append("dangling preposition")
    if len(phrase.split()) > max_words:
        found.append("too long")
    return found


@dataclass(frozen=True)
class Assessment:
    """One breakdown measured: NC landmarks, the lost ones, order, keyphrase artefacts."""

    breakdown: Breakdown
    landmarks: tuple[str, ...]
    lost: tuple[str, ...]
    in_order: bool
    artefacts: tuple[tuple[str, str], ...]  # (keyphrase, artefact)


def assess(bd: Breakdown, max_words: int) -> Assessment:
    """Measure ``bd`` (made with ``max_words``) against its own NC."""
    names = tuple(find_landmarks(bd.nc))
    lost = tuple(n for n in names if not preserved(n, bd.keyphrases))
    found = tuple((k, a) for k in bd.keyphrases for a in artefacts(k, max_words))
    return Assessment(bd, names, lost, _in_order(names, bd.keyphrases), found)


def _in_order(names: tuple[str, ...], phrases: tuple[str, ...]) -> bool:
    """Whether each kept landmark is named at or after the keyphrase of the one before
    (a landmark named twice may be matched by any keyphrase that names it)."""
    at = 0
    for name in names:
        hits = [i for i, k in enumerate(phrases) if preserved(name, (k,))]
        if not hits:
            continue
        later = [i for i in hits if i >= at]
        if not later:
            return False
        at = later[0]
    return True
