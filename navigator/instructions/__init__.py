"""Instruction breakdown: Navigation/Activity Component split, NC keyphrases, hints.

CLIP-Nav (Dorbala et al., 2022) splits a REVERIE instruction into a Navigation Component
(NC, where to go) and an Activity Component (AC, what to do there), then breaks the NC into
short keyphrases that CLIP scores one at a time. Modules: :mod:`~.split` (NC/AC),
:mod:`~.segments` (a clause cut at its prepositions), :mod:`~.phrases` (the rule-based
keyphrase methods), :mod:`~.llm` (the LLM method's endpoint), :mod:`~.hints` (directions
that CLIP cannot see, for the navigator), :mod:`~.landmarks` (the rooms, objects and levels
a text names), :mod:`~.relations` (an activity's head and landmark), :mod:`~.quality` (how
well a method keeps them), :mod:`~.breakdown` (all together).

There is no parser-based method: no English tagging or parsing model is an official package
on PyPI (spaCy's and Stanza's models and NLTK's tagger data are downloaded from elsewhere at
install or run time; the PyPI uploads of spaCy models are third-party copies).
"""

from clipnav.navigator.instructions.breakdown import (
    BREAKDOWN_METHODS,
    KEYPHRASE_SOURCES,
    Breakdown,
    BreakdownMethod,
    KeyphraseSource,
    NoLandmarkError,
    analyse,
    break_down,
    keyphrases,
)
from clipnav.navigator.instructions.hints import HINT_KINDS, HintError, HintKind, NavHint
from clipnav.navigator.instructions.landmarks import find_landmarks
from clipnav.navigator.instructions.phrases import DEFAULT_MAX_WORDS, shorten
from clipnav.navigator.instructions.segments import segments
from clipnav.navigator.instructions.split import (
    EMPTY_MESSAGE,
    InstructionError,
    clause_kind,
    normalise,
    split_instruction,
)
from clipnav.navigator.instructions.vocabulary import ROOM_WORDS

__all__ = [
    "BREAKDOWN_METHODS",
    "DEFAULT_MAX_WORDS",
    "EMPTY_MESSAGE",
    "HINT_KINDS",
    "KEYPHRASE_SOURCES",
    "ROOM_WORDS",
    "Breakdown",
    "BreakdownMethod",
    "HintError",
    "HintKind",
    "InstructionError",
    "KeyphraseSource",
    "NavHint",
    "NoLandmarkError",
    "analyse",
    "break_down",
    "clause_kind",
    "find_landmarks",
    "keyphrases",
    "normalise",
    "segments",
    "shorten",
    "split_instruction",
]
