"""Keyphrases of a Navigation Component by rules: the "prepositions" and "steps" methods.

The NC is first rewritten into plain clauses: subordinate clauses become steps ("when you
reach the hallway" -> "go to the hallway"), relative clauses attach to their noun ("the
bathroom that is next to the gym" -> "the bathroom next to the gym", "that has" -> "with"),
and direction and motion phrases leave the text as hints (:mod:`~.hints`). Each clause is
then cut at "and"/"then" before a preposition ("and down the hall") and at prepositions:

- ``"prepositions"`` (the paper's): the pieces in text order, each preposition staying with
  the phrase that follows.
- ``"steps"``: the pieces in the order a robot visits them. Containers come before their
  contents ("inside the bedroom" -> "enter the bedroom" first); reference landmarks come
  before what they locate ("the kitchen next to the dining room" -> "go to the dining
  room", then "walk into the kitchen"); paths ("through", "past", "down") come first too;
  goals ("to", "into", "toward") come after the phrase they end.

A phrase longer than ``max_words`` is split, never cut: at its last preposition, then at a
coordinating "and" ("between the living room and the kitchen"), so every landmark keeps a
keyphrase; only a piece that still does not fit loses words (:func:`shorten`). Phrases with
nothing but verbs, directions and function words ("go in", "wait there") are dropped, and
no keyphrase ends in, or doubles, a determiner.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

from clipnav.navigator.instructions.hints import HintKind, take_hints
from clipnav.navigator.instructions.landmarks import is_landmark_word
from clipnav.navigator.instructions.segments import (
    has_content,
    preposition_at,
    segments,
    trim_conjunctions,
)
from clipnav.navigator.instructions.split import (
    POLITE_END,
    InstructionError,
    clauses,
    strip_fillers,
    words_of,
)
from clipnav.navigator.instructions.vocabulary import (
    ACTIVITY_VERBS,
    DETERMINERS,
    FUNCTION_WORDS,
    LINK_PARTICIPLES,
    NAVIGATION_VERBS,
    PARTICLES,
    PREPOSITION_WORDS,
    RELATION,
    ROOM_WORDS,
    STOP_VERBS,
)

DEFAULT_MAX_WORDS = 6
_PREP_ALT = "|".join(sorted((re.escape(p) for p in RELATION if p != "with"), key=len, reverse=True))
_LINKS = "|".join(sorted(LINK_PARTICIPLES))
# (pattern, replacement) applied in order to the whole NC.
_REWRITES: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(p), r)
    for p, r in (
        (r"\ban (?=(?:take|go|turn|walk|head|enter|exit)\b)", "and "),  # "room an take a left"
        (
            r"\b(?:when|once|until|till|after|as soon as) (?:you(?:'ve| have| get| are)? )?"
            r"(?:reach(?:ed)?|get to|come to|arrive at|see)\b",
            ", go to",
        ),
        (r"\b(?:when|once|after) (?:you(?:'ve| have)? )?pass(?:ed)?\b", ", go past"),
        (r"\bonce (?:you(?:'re| are) )?(?=(?:inside|in|through)\b)", ""),
        (r"\bonce (?:you(?:'re| are) )?out\b", ""),
        (r"\bpassing(?: by)?\b", ", go past"),
        (r"\bthere(?: is|'s| are)\b", "with"),
        (r"\b\d+ (?:feet|foot|meters|metres|steps) (?:away )?(?:from|before|of)\b", "near"),
        (r"\blooking (?=(?:into|at|toward|towards|out)\b)", ""),
        (r"\b(?:that|which)(?: has| have| contains?| includes?)\b|\bcontaining\b", "with"),
        (r"\b(?:that|which) leads? (?:in)?to\b|\bleading (?:in)?to\b", "to"),
        (
            rf"\b(?:that|which|who)(?:'s| is| are)(?: (?:{_LINKS}))? (?=(?:{_PREP_ALT})\b)",
            "",
        ),
        (rf"\b(?:{_LINKS}) (?=(?:{_PREP_ALT})\b)", ""),
        (r"\b(?:is|are) (?=(?:a|an|the)\b)", "and "),  # "the second door is a powder room"
        (r"\b(?:halfway|immediately|directly|both|either|just|only)\b", ""),
    )
)
# "and"/"then" before a preposition starts a new piece of route ("and down the hallway").
_SUBCLAUSE = re.compile(
    r"\b(?:and|then|and then)\s+(?=(?:into|through|down|up|past|to|toward|towards|around|"
    r"across|along|out|onto)\b)|\bthen\s+(?=\S)"
)
# Verbs that start a step even without "and" or a comma before them.
_RUN_ON_VERBS = frozenset(["enter", "exit", "wait", "stop", "walk", "go", "head", "leave"])
# Prepositions no determiner can precede ("the nearest door" has an adjective instead).
_CORE_PREPOSITIONS = frozenset([
    "of", "to", "in", "into", "on", "at", "by", "with", "from", "through", "past", "toward",
    "towards", "onto", "for", "near", "beside", "behind", "under", "above", "below",
    "between", "across", "along", "around", "via", "within", "down", "up",
])  # fmt: skip


@dataclass(frozen=True)
class Piece:
    """A phrase or a hint, in the order the breakdown found them."""

    phrase: str | None = None
    hint: tuple[HintKind, str, str] | None = None

    def __post_init__(self) -> None:
        if (self.phrase is None) == (self.hint is None):
            raise InstructionError(f"a piece is a phrase or a hint, got {self!r}")


def _cut_points(words: list[str]) -> list[int]:
    """Word indices where a preposition starts after some content (never inside "next to")."""
    cuts: list[int] = []
    j = 1
    while j < len(words):
        prep = preposition_at(words, j)
        if prep is not None and has_content(words[:j]):
            cuts.append(j)
            j += len(prep)
        else:
            j += 1
    return cuts


def tidy(words: list[str]) -> list[str]:
    """No doubled determiner ("the the"), none before a preposition or at the end."""
    out: list[str] = []
    for w in words:
        if out and out[-1] in DETERMINERS and w in DETERMINERS:
            out[-1] = w  # "the the", "the a": the later one is the one meant
            continue
        out.append(w)
    while out and out[-1] in DETERMINERS | {"and", "or", "of"}:
        out.pop()
    return [
        w
        for k, w in enumerate(out)
        if not (w in DETERMINERS and k + 1 < len(out) and out[k + 1] in _CORE_PREPOSITIONS)
    ]


def _truncate(words: list[str], max_words: int) -> list[str]:
    """Drop words until ``max_words`` remain: first modifiers before the first landmark
    word ("the very big old wooden kitchen table" -> "the wooden kitchen table"), then the
    lead-in from its start ("go to the bathroom" -> "to the bathroom" -> "the bathroom"),
    then an "of" phrase after a landmark ("picture of the two men talking" -> "picture"),
    then the noun phrase from its start."""
    skip = NAVIGATION_VERBS | ACTIVITY_VERBS | PARTICLES | FUNCTION_WORDS | PREPOSITION_WORDS
    n_lead = next((k for k, w in enumerate(words) if w not in skip), len(words))
    lead, content = words[:n_lead], words[n_lead:]
    first = next((k for k, w in enumerate(content) if is_landmark_word(w)), len(content) - 1)
    k = 0
    while len(lead) + len(content) > max_words and k < first:
        if content[k] in FUNCTION_WORDS or content[k + 1] == "of":
            k += 1
        else:
            del content[k]
            first -= 1
    while len(lead) + len(content) > max_words and lead:
        del lead[0]
    if len(content) > max_words and "of" in content:
        of = content.index("of")
        if any(is_landmark_word(w) for w in content[:of]):
            content = content[:of]
    while len(content) > max_words:
        del content[0]
        while len(content) > 1 and content[0] in PREPOSITION_WORDS:
            del content[0]
    return lead + content


def shorten(phrase: str, max_words: int = DEFAULT_MAX_WORDS) -> str:
    """At most ``max_words`` words: drop fillers, then cut attachments, then truncate."""
    words = strip_fillers(words_of(POLITE_END.sub("", phrase.lower())))
    while len(words) > max_words:
        cuts = _cut_points(words)
        if not cuts:
            break
        words = words[: cuts[-1]]
    if len(words) > max_words:
        words = _truncate(words, max_words)
    return " ".join(tidy(words))


def split_long(phrase: str, max_words: int) -> list[str]:
    """``phrase`` in pieces of at most ``max_words`` words where cuts allow: at the last
    preposition, then at a coordinating "and"/"or"; a piece that cannot be cut is shortened."""
    words = strip_fillers(words_of(POLITE_END.sub("", phrase.lower())))
    if len(words) <= max_words:
        return [" ".join(tidy(words))] if words else []
    cuts = _cut_points(words)
    if not cuts:
        cuts = [j for j, w in enumerate(words) if w in ("and", "or") and 0 < j < len(words) - 1]
    if not cuts:
        return [shorten(" ".join(words), max_words)]
    j = cuts[-1]
    head, tail = words[:j], trim_conjunctions(words[j:])
    return split_long(" ".join(head), max_words) + split_long(" ".join(tail), max_words)


def prepare(nc: str) -> str:
    """The NC with subordinate and relative clauses rewritten (see the module docstring)."""
    out = f" {nc} "
    for pattern, replacement in _REWRITES:
        out = pattern.sub(replacement, out)
    return " ".join(out.split())


def _run_on(words: list[str]) -> list[list[str]]:
    """Words cut before a verb that follows a noun without a separator ("turn right enter
    the second door wait in the bathroom")."""
    out: list[list[str]] = [[]]
    for k, w in enumerate(words):
        after_noun = k > 0 and has_content([words[k - 1]]) and words[k - 1] not in DETERMINERS
        if w in _RUN_ON_VERBS and after_noun and out[-1]:
            out.append([])
        out[-1].append(w)
    return out


def route_pieces(nc: str) -> Iterator[tuple[list[Piece], list[str]]]:
    """Per piece of route: its hints (and a stop hint) and the words that are left."""
    for clause in clauses(prepare(nc)) if nc else []:
        for sub in _SUBCLAUSE.split(clause.text):
            hints: list[Piece] = []
            for part in take_hints(" ".join(words_of(sub))):
                if not isinstance(part, str):
                    hints.append(Piece(hint=part))
                    continue
                for words in _run_on(strip_fillers(part.split())):
                    if len(words) > 1 and words[0] == "to" and words[1] in NAVIGATION_VERBS:
                        words = words[1:]  # "turn left to exit the room"
                    if words and words[0] in STOP_VERBS:
                        words = words[1:]
                        hints.append(Piece(hint=("stop", _stop_landmark(words), "stop")))
                    yield hints, words
                    hints = []
            if hints:
                yield hints, []


def _stop_landmark(words: list[str]) -> str:
    """The noun phrase a stop clause names ("in front of the fireplace" -> "the
    fireplace"), or ""."""
    prep = preposition_at(words, 0)
    rest = words[len(prep) :] if prep else words
    first = segments(" ".join(rest))[0][1] if rest else []
    return " ".join(tidy(first)) if has_content(first) else ""


def by_prepositions(nc: str) -> list[Piece]:
    out: list[Piece] = []
    for hints, words in route_pieces(nc):
        out.extend(hints)
        for prep, seg in segments(" ".join(words)):
            lead = [prep] if prep and prep != "and" else []
            out.append(Piece(phrase=" ".join(lead + seg)))
    return out


def _step_text(prep: str, words: list[str]) -> str:
    relation = RELATION.get(prep, "landmark")  # "and": a second landmark
    np_ = " ".join(words)
    if relation == "container":
        return f"enter {np_}" if ROOM_WORDS & set(words) else f"go to {np_}"
    if relation == "landmark":
        if prep.startswith("at the end of"):
            return f"go to the end of {np_}"
        return f"go to {np_}"
    if relation == "source":
        return f"exit {np_}"
    if relation == "attribute":
        return f"{prep} {np_}"
    return f"go {prep} {np_}"


def _head_step(head: list[str]) -> str:
    """A head that starts with a preposition ("in the kitchen", after "stop") as a step."""
    prep = preposition_at(head, 0)
    if prep is None:
        return " ".join(head)
    return _step_text(" ".join(prep), head[len(prep) :])


def by_steps(nc: str) -> list[Piece]:
    out: list[Piece] = []
    for hints, words in route_pieces(nc):
        out.extend(hints)
        segs = segments(" ".join(words))
        head = _head_step(segs[0][1])
        before: list[str] = []
        after: list[str] = []
        last: tuple[list[str], int] | None = None  # the step the previous segment made
        relation, prep_of_last = "", ""
        for prep, seg in segs[1:]:
            if prep is None:
                continue
            if prep == "and" and relation:  # a conjunct follows its sibling in text order
                if relation == "attribute":
                    extra = f" and {' '.join(seg)}"
                else:
                    assert last is not None
                    steps, at = last
                    at = at if steps is before else at + 1  # ``before`` is reversed below
                    steps.insert(at, _step_text(prep_of_last, seg))
                    last = (steps, at)
                    continue
            else:
                relation = RELATION.get(prep, "landmark")
                extra = f" {prep} {' '.join(seg)}"
            if relation == "attribute":  # "with the blue bed" qualifies the last noun
                if last is None:
                    head += extra
                else:
                    last[0][last[1]] += extra
                continue
            steps = after if relation == "goal" else before
            steps.append(_step_text(prep, seg))
            last = (steps, len(steps) - 1)
            prep_of_last = prep
        out.extend(Piece(phrase=p) for p in [*reversed(before), *([head] if head else []), *after])
    return out
