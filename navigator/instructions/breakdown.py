"""The breakdown: NC, AC, keyphrases and navigator hints of one instruction.

Keyphrases come from the rules of :mod:`~.phrases` ("prepositions", "steps") or from a chat
model (``"llm"``, :mod:`navigator.instructions.llm`); hints always come from the rules (with "llm",
only stop hints, after the last keyphrase). Consecutive
duplicate keyphrases are dropped, and every keyphrase has at most ``max_words`` words.

When an instruction has no separate activity (all route, as in R2R, or all activity, as in
"Rearrange the objects on the dining room table"), :attr:`Breakdown.stop_phrase` says what
ends the episode: the AC if there is one, else the landmark of the last stop hint ("stop
near the rug" -> "the rug"), else the last keyphrase.

Every instruction navigates: when the NC names no landmark ("go", "turn around", "walk
forward"), the keyphrases come from the AC as for an instruction that is only an activity
("Go and clean the washbasin in the bathroom" navigates by its locative, "enter the
bathroom", then "clean the washbasin"; "go and water the plant" explores on "water the
plant"); with no AC, or an AC that names nothing, the keyphrase is the text itself, cut to
``max_words``. :attr:`Breakdown.keyphrase_source` says which.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from clipnav.navigator.instructions.hints import NavHint
from clipnav.navigator.instructions.llm import LLMConfig, break_into_steps
from clipnav.navigator.instructions.phrases import (
    DEFAULT_MAX_WORDS,
    Piece,
    by_prepositions,
    by_steps,
    route_pieces,
    split_long,
)
from clipnav.navigator.instructions.segments import has_content
from clipnav.navigator.instructions.split import InstructionError, split_instruction, words_of
from clipnav.sim.errors import ConfigError

BreakdownMethod = Literal["prepositions", "steps", "llm"]
BREAKDOWN_METHODS: tuple[str, ...] = get_args(BreakdownMethod)
KeyphraseSource = Literal["nc", "ac", "text"]
KEYPHRASE_SOURCES: tuple[str, ...] = get_args(KeyphraseSource)


@dataclass(frozen=True)
class Breakdown:
    """An instruction broken down: NC, AC (None if there is none), the NC's keyphrases and
    the direction and motion hints taken out of them.

    ``nc`` and ``ac`` are lower-cased with whitespace collapsed and end punctuation removed;
    ``keyphrases`` are at most ``max_words`` words each, in the order they are to be used;
    each hint's ``keyphrase_index`` is at most ``len(keyphrases)``. ``keyphrase_source``:
    "nc", the keyphrases are the NC's; "ac", the NC names no landmark and they are the AC's;
    "text", neither names one and the keyphrase is the text itself (module docstring).
    """

    instruction: str
    nc: str
    ac: str | None
    keyphrases: tuple[str, ...]
    method: BreakdownMethod
    hints: tuple[NavHint, ...] = ()
    keyphrase_source: KeyphraseSource = "nc"

    def __post_init__(self) -> None:
        check_method(self.method)
        if self.keyphrase_source not in KEYPHRASE_SOURCES:
            raise InstructionError(
                f"unknown keyphrase source {self.keyphrase_source!r}; choose one of "
                f"{list(KEYPHRASE_SOURCES)}"
            )
        if not isinstance(self.keyphrases, tuple) or not all(
            isinstance(k, str) and k.strip() for k in self.keyphrases
        ):
            raise InstructionError(
                f"keyphrases must be a tuple of non-empty str, got {self.keyphrases!r}"
            )
        for hint in self.hints:
            if hint.keyphrase_index > len(self.keyphrases):
                raise InstructionError(
                    f"hint {hint!r} points past the {len(self.keyphrases)} keyphrases"
                )

    @property
    def activity_kind(self) -> Literal["separate", "whole", "none"]:
        """ "separate": an AC after the NC; "whole": the instruction is only an activity,
        its own NC and AC; "none": no activity clause (the AC is None)."""
        if self.ac is None:
            return "none"
        return "whole" if self.ac == self.nc else "separate"

    @property
    def stop_phrase(self) -> str:
        """What ends the episode: the AC, else the last stop landmark, else the last
        keyphrase (see the module docstring)."""
        if self.ac is not None:
            return self.ac
        stops = [h.value for h in self.hints if h.kind == "stop" and h.value]
        return stops[-1] if stops else self.keyphrases[-1]


class NoLandmarkError(InstructionError):
    """A navigation component names no landmark: no keyphrase is left in it
    (:func:`break_down` then navigates by the AC or the text; see the module docstring)."""

    def __init__(self, nc: str, hints: tuple[NavHint, ...] = ()) -> None:
        super().__init__(f"no keyphrases left in navigation component {nc!r}: it names no landmark")
        self.nc = nc
        self.hints = hints


def check_method(method: str) -> None:
    if method not in BREAKDOWN_METHODS:
        raise ConfigError(
            f"unknown breakdown method {method!r}; choose one of {list(BREAKDOWN_METHODS)}"
        )


def _fold(pieces: list[Piece], max_words: int) -> tuple[tuple[str, ...], tuple[NavHint, ...]]:
    phrases: list[str] = []
    hints: list[NavHint] = []
    for piece in pieces:
        if piece.hint is not None:
            kind, value, text = piece.hint
            hints.append(NavHint(kind, value, len(phrases), text))
            continue
        assert piece.phrase is not None
        for short in split_long(piece.phrase, max_words):
            if short and has_content(short.split()) and (not phrases or phrases[-1] != short):
                phrases.append(short)
    return tuple(phrases), tuple(hints)


def analyse(
    nc: str,
    method: BreakdownMethod = "steps",
    max_words: int = DEFAULT_MAX_WORDS,
    llm: LLMConfig | None = None,
) -> tuple[tuple[str, ...], tuple[NavHint, ...]]:
    """Keyphrases and hints of a navigation component."""
    check_method(method)
    if not isinstance(max_words, int) or max_words < 1:
        raise ConfigError(f"max_words must be an int >= 1, got {max_words!r}")
    if method == "llm":
        config = llm if llm is not None else LLMConfig.from_env()
        steps = [Piece(phrase=s) for s in break_into_steps(nc, config)]
        phrases, _ = _fold(steps, max_words)
        # the model's steps cannot be matched to the rules' pieces: stop hints only, last
        stops = [p.hint for group, _ in route_pieces(nc) for p in group if p.hint is not None]
        out_hints = tuple(
            NavHint(kind, value, len(phrases), text)
            for kind, value, text in stops
            if kind == "stop"
        )
    else:
        pieces = by_prepositions(nc) if method == "prepositions" else by_steps(nc)
        phrases, out_hints = _fold(pieces, max_words)
    if not phrases:
        raise NoLandmarkError(nc, out_hints)
    return phrases, out_hints


def keyphrases(
    nc: str,
    method: BreakdownMethod = "steps",
    max_words: int = DEFAULT_MAX_WORDS,
    llm: LLMConfig | None = None,
) -> tuple[str, ...]:
    """Keyphrases of a navigation component (see :mod:`~.phrases` for the methods).

    ``llm`` configures the "llm" method (default: ``LLMConfig.from_env()``).
    """
    return analyse(nc, method, max_words, llm)[0]


def break_down(
    text: str,
    method: BreakdownMethod = "steps",
    max_words: int = DEFAULT_MAX_WORDS,
    llm: LLMConfig | None = None,
) -> Breakdown:
    """Split ``text`` into NC and AC, break the NC into keyphrases and take out its hints;
    an NC that names no landmark takes its keyphrases from the AC, else from the text
    (see the module docstring). Raises InstructionError only for text with no words."""
    nc, ac = split_instruction(text)
    try:
        phrases, hints = analyse(nc, method=method, max_words=max_words, llm=llm)
        return Breakdown(text, nc, ac, phrases, method, hints)
    except NoLandmarkError as no_landmark:
        hints = no_landmark.hints
    if ac is not None and ac != nc:
        try:
            phrases, _ = analyse(ac, method=method, max_words=max_words, llm=llm)
            return Breakdown(text, nc, ac, phrases, method, hints, keyphrase_source="ac")
        except NoLandmarkError:
            pass
    whole = tuple(split_long(ac or nc, max_words)) or (" ".join(words_of(nc)[:max_words]),)
    return Breakdown(text, nc, ac, whole, method, hints, keyphrase_source="text")
