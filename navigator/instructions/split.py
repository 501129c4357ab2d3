"""Normalising an instruction, cutting it into clauses and splitting it into NC and AC.

The Activity Component is the clause with the task verb (clean, open, pick up, bring, turn
off...) after the last clause that moves the agent, and runs to the end ("pick up the cup
and bring it to the table" is one AC); the Navigation Component is everything before it.
Clauses are joined by "and", "and then", "then", commas, semicolons or full stops; a piece
that does not start with a verb belongs to the clause before it ("the table and chairs").
A piece that starts with a word of no list, followed by a determiner or particle ("roll the
ball", "declutter the shelf"), is taken for an activity: a verb is what starts a clause.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from clipnav.navigator.instructions.vocabulary import (
    ACTIVITY_VERBS,
    DETERMINERS,
    FILLERS,
    NAVIGATION_VERBS,
    ORDER_FILLERS,
    PARTICLES,
    PREPOSITION_WORDS,
)
from clipnav.sim.errors import ClipNavError

EMPTY_MESSAGE = (
    "instruction is empty; expected text such as 'Go to the kitchen and clean the stove'"
)
ClauseKind = Literal["navigation", "activity", "other"]


class InstructionError(ClipNavError, ValueError):
    """An instruction cannot be parsed (empty, or nothing left to navigate by)."""


# Verbs that are navigation only before one of these words ("take a left", "move to").
_AMBIGUOUS_NAV_NEXT = {
    "take": {"a", "the", "left", "right"},
    "make": {"a"},
    "move": {"to", "toward", "towards", "into", "in", "out", "through", "past", "forward"},
    "get": {"to", "into", "in", "out", "through", "past", "down", "up", "back"},
    "return": {"to", "into", "back"},
    "leave": {"the", "this", "through", "by"},
}
_TAKE_NAV_OBJECTS = frozenset(
    ["left", "right", "stairs", "staircase", "elevator", "lift", "hallway", "hall", "corridor"]
)
# Clause separators: "and", "then", "and then", commas, semicolons, sentence ends.
_SEPARATOR = re.compile(
    r"\s*(?:[,;]|\.(?=\s))?\s*\b(?:and\s+then|then|and)\b\s*|\s*(?:[,;]|\.(?=\s))\s*"
)
POLITE_END = re.compile(r"(?:[,;.!?\s]+(?:please|thanks|thank you))+[.!]*$")
TRAILING = re.compile(r"(?:\s*(?:[,;.!?]|\band\b|\bthen\b))+\s*$")
# Words after which an unknown first word is read as a verb ("roll the ball").
_VERB_OBJECT_START = DETERMINERS | PARTICLES | {"all", "some", "off", "me", "them", "it"}
_NOT_VERBS = DETERMINERS | PREPOSITION_WORDS | FILLERS | {"is", "are", "there", "when", "once"}


@dataclass(frozen=True)
class Clause:
    start: int  # character offset in the normalised text
    text: str
    kind: ClauseKind


def normalise(text: str) -> str:
    """Lower-case, collapse whitespace, drop end punctuation and a closing "please" or
    "thanks"; raise :class:`InstructionError` on empty text."""
    if not isinstance(text, str):
        raise InstructionError(f"instruction must be a str, got {type(text).__name__}")
    out = " ".join(text.replace("\u2019", "'").lower().split())
    out = TRAILING.sub("", POLITE_END.sub("", out)).strip()
    if not out:
        raise InstructionError(EMPTY_MESSAGE)
    return out


def words_of(phrase: str) -> list[str]:
    """The words of ``phrase`` without punctuation (quotes included)."""
    return re.sub(r"[,;.!?\"()]", " ", phrase).split()


def is_filler(word: str, next_word: str | None) -> bool:
    """Whether ``word`` is filler; "first", "next", "then" only before a verb ("next to")."""
    if word not in FILLERS:
        return False
    verbs = NAVIGATION_VERBS | ACTIVITY_VERBS | FILLERS
    return word not in ORDER_FILLERS or next_word is None or next_word in verbs


def strip_fillers(words: list[str]) -> list[str]:
    while words and is_filler(words[0], words[1] if len(words) > 1 else None):
        words = words[1:]
    return words


def _strip_leading_fillers(norm: str) -> str:
    """``strip_fillers`` on text, keeping its punctuation ("first, go ..." -> "go ...")."""
    while m := re.match(r"([a-z']+)[,;.]?(?:\s+|$)", norm):
        following = words_of(norm[m.end() :])
        if not is_filler(m.group(1), following[0] if following else None):
            break
        norm = norm[m.end() :]
    return norm


def clause_kind(clause: str) -> ClauseKind:
    """Classify a clause by its first verb (after fillers such as "please" or "then")."""
    words = strip_fillers(words_of(clause))
    if not words:
        return "other"
    verb, nxt = words[0], words[1] if len(words) > 1 else ""
    if verb in ("turn", "switch"):
        return "activity" if nxt in ("on", "off") or words[-1] in ("on", "off") else "navigation"
    if verb in _AMBIGUOUS_NAV_NEXT:
        if verb == "take" and nxt in ("a", "the"):
            is_nav = len(words) > 2 and words[2] in _TAKE_NAV_OBJECTS
        elif verb == "make":
            is_nav = nxt == "a" and len(words) > 2 and words[2] in ("left", "right", "u-turn")
        else:
            is_nav = nxt in _AMBIGUOUS_NAV_NEXT[verb]
        return "navigation" if is_nav else "activity"
    if verb in ACTIVITY_VERBS:
        return "activity"
    if verb in NAVIGATION_VERBS:
        return "navigation"
    if verb not in _NOT_VERBS and nxt in _VERB_OBJECT_START and not verb.endswith("ing"):
        return "activity"  # a verb of no list: "roll the ball", "declutter the shelf"
    return "other"


def clauses(norm: str) -> list[Clause]:
    """Split at separators; a piece that does not start with a verb joins the one before."""
    pieces: list[tuple[int, int]] = []
    pos = 0
    for m in _SEPARATOR.finditer(norm):
        if m.start() > pos:
            pieces.append((pos, m.start()))
        pos = m.end()
    if pos < len(norm):
        pieces.append((pos, len(norm)))
    out: list[Clause] = []
    for start, end in pieces:
        if not strip_fillers(words_of(norm[start:end])):
            continue  # "first," or "then," alone
        kind = clause_kind(norm[start:end])
        if kind == "other" and out:
            prev = out[-1]
            out[-1] = Clause(prev.start, norm[prev.start : end], prev.kind)
        else:
            out.append(Clause(start, norm[start:end], kind))
    return out


def split_instruction(text: str) -> tuple[str, str | None]:
    """Split an instruction into (NC, AC).

    The AC begins at the first activity clause after the last navigation clause and runs to
    the end. Without an activity clause the AC is None (the instruction is all route, as in
    R2R). An instruction that is only an activity ("clean the stove in the kitchen") is
    also its own NC: the robot still has to reach the place it names.
    """
    norm = _strip_leading_fillers(normalise(text))
    if not norm:
        raise InstructionError(f"instruction {text!r} has only filler words")
    found = clauses(norm)
    last_nav = max((i for i, c in enumerate(found) if c.kind == "navigation"), default=-1)
    ac_index = next((i for i, c in enumerate(found) if i > last_nav and c.kind == "activity"), None)
    if ac_index is None:
        return norm, None
    ac = " ".join(strip_fillers(norm[found[ac_index].start :].split()))
    if ac_index == 0:
        return norm, ac
    nc = TRAILING.sub("", norm[: found[ac_index].start]).strip()
    return nc, ac
