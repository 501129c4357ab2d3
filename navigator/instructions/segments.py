"""One clause cut at its prepositions (:func:`segments`): the head, then each preposition
with the noun phrase that follows; what counts as content (:func:`has_content`)."""

from __future__ import annotations

import re

from clipnav.navigator.instructions.split import words_of
from clipnav.navigator.instructions.vocabulary import (
    ACTIVITY_VERBS,
    DETERMINERS,
    FILLERS,
    FUNCTION_WORDS,
    NAVIGATION_VERBS,
    PARTICLES,
    PREPOSITIONS,
    PRONOUNS,
    STOP_VERBS,
)

# "on the right", "to your left", "on the left hand side": a side, not a place to go.
_DIRECTION_TAIL = re.compile(
    r"^(?:on|to|at) (?:the |your )?(?:left|right)(?: (?:hand )?side)?(?= |$)"
)
_NO_CONTENT = (
    NAVIGATION_VERBS
    | ACTIVITY_VERBS
    | PARTICLES
    | FUNCTION_WORDS
    | FILLERS
    | PRONOUNS
    | STOP_VERBS
    | {"side", "hand", "far", "way", "going", "walking", "all"}
)


def has_content(words: list[str]) -> bool:
    """Whether some word is more than a verb, direction, pronoun or function word."""
    return any(w not in _NO_CONTENT for w in words)


def preposition_at(words: list[str], i: int) -> tuple[str, ...] | None:
    """The preposition (as words) that starts at ``words[i]``, if any."""
    for prep in PREPOSITIONS:
        if tuple(words[i : i + len(prep)]) == prep:
            return prep
    return None


def segments(clause: str) -> list[tuple[str | None, list[str]]]:
    """Cut one clause at prepositions: [(None, head words), (prep, noun phrase words), ...].

    A preposition does not cut while the phrase so far has no content word ("walk into",
    "turn left into", "go down"), nor when it only gives a side ("on the right", "to your
    left"), which stays with the phrase it qualifies. Conjunctions at either end of a piece
    and pieces that name only a pronoun ("in it") are dropped.
    """
    words = words_of(clause)
    out: list[tuple[str | None, list[str]]] = [(None, [])]
    i = 0
    while i < len(words):
        prep = preposition_at(words, i)
        if prep is not None and has_content(out[-1][1]):
            rest = words[i:]
            tail = _DIRECTION_TAIL.match(" ".join(rest))
            n_tail = len(tail.group(0).split()) if tail else 0
            if tail and (len(rest) == n_tail or rest[n_tail] != "of"):
                out[-1][1].extend(rest[:n_tail])
                i += n_tail
                continue
            out.append((" ".join(prep), []))
            i += len(prep)
            continue
        out[-1][1].append(words[i])
        i += 1
    cleaned: list[tuple[str | None, list[str]]] = []
    for p, ws in out:
        for k, part in enumerate(_conjuncts(ws) if p is not None else [ws]):
            part = trim_conjunctions(part)
            if p is None or (part and not all(w in PRONOUNS for w in part)):
                cleaned.append((p if k == 0 else "and", part))
    return cleaned


def _conjuncts(words: list[str]) -> list[list[str]]:
    """A noun phrase cut at "and"/"or" before a determiner ("the hall and a room")."""
    out: list[list[str]] = [[]]
    for k, w in enumerate(words):
        if w in ("and", "or") and k + 1 < len(words) and words[k + 1] in DETERMINERS:
            out.append([])
        else:
            out[-1].append(w)
    return out


def trim_conjunctions(words: list[str]) -> list[str]:
    """``words`` without "and", "or", "then" at either end."""
    while words and words[-1] in ("and", "or", "then"):
        words = words[:-1]
    while words and words[0] in ("and", "or", "then"):
        words = words[1:]
    return words
