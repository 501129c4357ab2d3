"""Nearness relations in an activity: its head ("water the plant") and its landmark
("the blanket") in "water the plant beside the blanket"."""

from __future__ import annotations

from clipnav.navigator.instructions.segments import segments

NEAR_PREPOSITIONS: frozenset[str] = frozenset(
    {"beside", "besides", "next to", "near", "near to", "by", "close to", "alongside"}
)
"""Prepositions of a nearness relation between an activity's object and a landmark."""


def relation_of(phrase: str) -> tuple[str, str] | None:
    """(head, landmark) of a nearness relation: "water the plant beside the blanket" ->
    ("water the plant", "the blanket"); None when the phrase has none."""
    parts = segments(phrase)
    if len(parts) < 2 or parts[0][0] is not None:
        return None
    prep, words = parts[1]
    head = " ".join(parts[0][1])
    if prep not in NEAR_PREPOSITIONS or not words or not head.strip():
        return None
    return head, " ".join(words)


def head_of(phrase: str) -> str:
    """The words of ``phrase`` before its first preposition (the whole phrase if none)."""
    parts = segments(phrase)
    head = " ".join(parts[0][1]) if parts and parts[0][0] is None else ""
    return head if head.strip() else phrase
