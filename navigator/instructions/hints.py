"""Direction and motion phrases: what CLIP cannot see becomes a hint for the navigator.

"turn left", "walk straight", "go upstairs" and "stop near the rug" name no landmark a
camera image could match (or, for a stop, say what to do at one), so the breakdown takes
them out of the keyphrases and returns them as :class:`NavHint` values, each tied to the
keyphrase that is current when it applies. Each navigator documents what it does with
them (:mod:`navigator.policies.clip_nav`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal, get_args

from clipnav.sim.errors import ClipNavError

HintKind = Literal["turn", "straight", "level", "stop"]
HINT_KINDS: tuple[str, ...] = get_args(HintKind)
TURN_SIDES = ("left", "right", "around")
LEVEL_MOVES = ("up", "down")


class HintError(ClipNavError, ValueError):
    """A navigator hint with a kind or value that does not exist."""


@dataclass(frozen=True)
class NavHint:
    """One direction or motion phrase of the instruction.

    kind: "turn" (value "left", "right" or "around"), "straight" (value "ahead"), "level"
    (value "up" or "down": a level change), "stop" (value: the stop landmark, e.g. "the
    rug", or "" for a plain "stop"). keyphrase_index: the keyphrase that is current when
    the hint applies; ``len(keyphrases)`` means after the last one. text: the words it
    came from.
    """

    kind: HintKind
    value: str
    keyphrase_index: int
    text: str

    def __post_init__(self) -> None:
        if self.kind not in HINT_KINDS:
            raise HintError(f"unknown hint kind {self.kind!r}; choose one of {list(HINT_KINDS)}")
        valid = {"turn": TURN_SIDES, "straight": ("ahead",), "level": LEVEL_MOVES}.get(self.kind)
        if valid is not None and self.value not in valid:
            raise HintError(f"{self.kind} hint value {self.value!r} is not one of {list(valid)}")
        if not isinstance(self.keyphrase_index, int) or self.keyphrase_index < 0:
            raise HintError(f"keyphrase_index must be an int >= 0, got {self.keyphrase_index!r}")


_VERB = r"(?:turn|take|make|go|veer|bear|head|hang|swing|keep|walk|move)"
_TURN = re.compile(
    rf"\b{_VERB}(?: to the| to your)?(?: an?| the (?:first|second|third|next))?"
    r"(?: (?:hard|sharp|slight|immediate|quick|soft))? (left|right)\b(?! of\b)"
    r"(?: (?:again|one more time|once more))?"
)
_AROUND = re.compile(r"\b(?:turn (?:around|back)|make an? u-turn|turn 180 degrees)\b")
_STRAIGHT = re.compile(
    r"\b(?:straight ahead|straight|forward|ahead|all the way|as far as you can"
    r"|keep (?:going|walking)(?: straight)?)\b"
)
_LEVEL_WORD = re.compile(r"\b(?:go |walk |head |climb )?(upstairs|downstairs)\b")
_LEVEL_STAIRS = re.compile(
    r"\b(?:(up|down) (?:\w+ ){0,2}(?:stairs|staircase|stairway|steps|stair)"
    r"|(climb) the (?:stairs|staircase|stairway|steps))\b"
)
# A phrase that goes on ("turn left into the office") keeps a verb for what follows.
_GOES_ON = re.compile(
    r"^\s*(?:into|to|through|down|past|toward|towards|along|up|out)\b"
    r"(?!\s+(?:exit|enter|go|walk|leave|head)\b)"
)
HintFound = tuple[HintKind, str, str]


def take_hints(clause: str) -> list[str | HintFound]:
    """Take direction and motion phrases out of one clause.

    Returns, in text order, the pieces of text left and the (kind, value, text) hints
    found. A turn starts a new piece; one followed by a path or goal leaves "go" behind
    ("turn left into the office" -> "go into the office"); stairs stay (they are
    landmarks) and add a level hint.
    """
    found: list[tuple[int, int, HintKind, str, bool]] = []  # start, end, kind, value, cut
    for m in _LEVEL_WORD.finditer(clause):
        found.append(
            (m.start(), m.end(), "level", "up" if m.group(1) == "upstairs" else "down", True)
        )
    for m in _LEVEL_STAIRS.finditer(clause):
        move = "down" if m.group(1) == "down" else "up"
        found.append((m.start(), m.end(), "level", move, False))  # the stairs stay
    for m in _AROUND.finditer(clause):
        found.append((m.start(), m.end(), "turn", "around", True))
    for m in _TURN.finditer(clause):
        found.append((m.start(), m.end(), "turn", m.group(1), True))
    for m in _STRAIGHT.finditer(clause):
        found.append((m.start(), m.end(), "straight", "ahead", True))
    found.sort(key=lambda f: (f[0], -f[1]))
    out: list[str | HintFound] = []
    text, pos = "", 0
    for start, end, kind, value, cut in found:
        if start < pos:
            continue  # inside a longer match ("turn left" in "take a hard left")
        text += " " + clause[pos:start]
        if kind == "turn":
            out.append(" ".join(text.split()))
            text = "go" if _GOES_ON.match(clause[end:]) else ""
        out.append((kind, value, clause[start:end]))
        pos = end if cut else start
    out.append(" ".join((text + " " + clause[pos:]).split()))
    return [p for p in out if p]
