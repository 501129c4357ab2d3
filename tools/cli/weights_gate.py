"""The CLIP weights check of a `clipnav` command, made before anything heavy is imported.

A command that loads CLIP weights by a pretrained tag checks in its preflight that they
are cached or can be downloaded (:func:`navigator.scorers.clip_weights.weights_access`),
but only after its modules have imported torch, open_clip and mujoco: seconds spent before
the one-line error of a first run without network. :func:`gate` makes the same check from
the command line alone, before :func:`tools.cli.main.main` imports the commands, and
imports neither torch nor open_clip nor mujoco.

It decides only what it reads as the full parser will, and only when the command's
required options are there and the scene, benchmark, data folders and episodes file it
names exist as what they must be (the commands check those before the weights): anything
else (help, an abbreviated or misspelt option, an unknown navigator, a missing value, a
missing scene, a tag that only open_clip's table knows) is left to the command, which
reports it. Other mistakes on the same command line (a bad value of another option, an
unknown episode id) are reported after the weights are there.

Gated commands: `run` and `eval` (unless ``--navigator random`` or ``--scorer
semantic``), `bench --clip-pretrained TAG` and `grounding-train --init TAG`. `demo` is
not: it runs a grounder or the semantic oracle when CLIP's weights are missing, saying so.
"""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from clipnav.navigator.scorers.clip_weights import (
    DEFAULT_MODEL,
    DEFAULT_PRETRAINED,
    check_access,
    quick_lookup,
)
from clipnav.tools.grounding.config import TrainConfig

NAVIGATOR_DEFAULT = "seq-clip-nav"
SCORER_DEFAULT = "clip"
CLIP_NAVIGATORS = ("clip-nav", "seq-clip-nav", "value-map")
"""``NavigatorSpec``'s defaults and its navigators that score with CLIP (a test checks
they agree): the spec's module imports the policies, too heavy for this check."""
MISSPELT = 0.8
"""difflib ratio from which an unknown option may be a misspelling of a gated one."""


@dataclass(frozen=True)
class Gated:
    """Where a command names its CLIP weights: the flags of the model and of the weights
    and their defaults; ``navigated``: ``--navigator`` / ``--scorer`` say whether CLIP runs."""

    model_flag: str
    model_default: str
    weights_flag: str
    weights_default: str | None
    navigated: bool = False
    required: tuple[tuple[str, ...], ...] = ()
    """the command's required options: one of each group"""
    folders: tuple[str, ...] = ()
    """options that name existing folders (scenes, a benchmark, data)"""
    files: tuple[str, ...] = ()
    """options that name existing files (an episodes file)"""

    @property
    def flags(self) -> tuple[str, ...]:
        """The options that decide which weights load (an abbreviation of one, or a
        misspelling, leaves the decision to the command)."""
        nav = ("--navigator", "--scorer") if self.navigated else ()
        return (self.model_flag, self.weights_flag, *nav)


RUNS = ("--clip-model", DEFAULT_MODEL, "--clip-pretrained", DEFAULT_PRETRAINED, True)
GATED: dict[str, Gated] = {
    "run": Gated(
        *RUNS,
        required=(("--scene",), ("--episode",)),
        folders=("--scene",),
        files=("--episodes-file",),
    ),
    "eval": Gated(
        *RUNS,
        required=(("--scene", "--benchmark"), ("--out",)),
        folders=("--scene", "--benchmark"),
        files=("--episodes-file",),
    ),
    "bench": Gated("--clip-model", DEFAULT_MODEL, "--clip-pretrained", None),
    "grounding-train": Gated(
        "--model",
        TrainConfig.model,
        "--init",
        TrainConfig.init,
        required=(("--data",), ("--out",)),
        folders=("--data",),
    ),
}
"""The commands checked, as their parsers define them (a test compares them)."""


class _Unsure(Exception):
    """The command line is not read here as the full parser reads it."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _Unsure(message)


def command_of(argv: Sequence[str]) -> str | None:
    """The command of ``argv`` (its first word), None when an option comes before it."""
    for x in argv:
        return None if x.startswith("-") else x
    return None


def _unsure(extras: Sequence[str], flags: Sequence[str]) -> bool:
    """Whether an argument left unread may mean one of ``flags`` (or help) to the full
    parser: an abbreviation, a misspelling (:data:`MISSPELT`), ``-h``, ``--``."""
    known = (*flags, "--help")
    for x in extras:
        if x == "--" or (x.startswith("-") and not x.startswith("--") and "h" in x):
            return True
        name = x.split("=", 1)[0]
        if x.startswith("--") and (
            any(f.startswith(name) for f in known)
            or difflib.get_close_matches(name, known, n=1, cutoff=MISSPELT)
        ):
            return True
    return False


def _given(extras: Sequence[str]) -> set[str]:
    """The option names among ``extras`` (``--name`` and ``--name=value``)."""
    return {x.split("=", 1)[0] for x in extras if x.startswith("--")}


def _dest(flag: str) -> str:
    return flag.removeprefix("--").replace("-", "_")


def _exist(values: dict[str, Any], flags: Sequence[str], test: Callable[[Path], bool]) -> bool:
    """Whether every path given with ``flags`` passes ``test`` (is a folder, a file)."""
    return all(test(Path(v)) for flag in flags for v in values[_dest(flag)])


def weights_of(argv: Sequence[str]) -> tuple[str, str | None] | None:
    """(model, weights) the command of ``argv`` loads CLIP with; None when it loads none,
    is not gated, or the command line is not read here as its parser reads it."""
    command = command_of(argv)
    gated = GATED.get(command or "")
    if gated is None:
        return None
    p = _Parser(add_help=False, allow_abbrev=False)
    p.add_argument(gated.model_flag, default=gated.model_default)
    p.add_argument(gated.weights_flag, default=gated.weights_default)
    if gated.navigated:
        p.add_argument("--navigator", default=NAVIGATOR_DEFAULT)
        p.add_argument("--scorer", default=SCORER_DEFAULT)
    for flag in (*gated.folders, *gated.files):
        p.add_argument(flag, action="append", default=[])
    try:
        a, extras = p.parse_known_args(list(argv[1:]))
    except _Unsure:
        return None
    given = _given(argv[1:])
    if _unsure(extras, gated.flags) or not all(given & set(g) for g in gated.required):
        return None
    values = vars(a)
    if not _exist(values, gated.folders, Path.is_dir) or not _exist(
        values, gated.files, Path.is_file
    ):
        return None  # the command says what the path is
    if gated.navigated and (
        values["navigator"] not in CLIP_NAVIGATORS or values["scorer"] != "clip"
    ):
        return None  # the random walk, the semantic oracle, or an error of the parser
    model, weights = values[_dest(gated.model_flag)], values[_dest(gated.weights_flag)]
    return str(model), None if weights is None else str(weights)


def gate(argv: Sequence[str]) -> None:
    """:class:`~navigator.scorers.clip_weights.ClipWeightsError` (one line) when the
    command of ``argv`` loads CLIP weights by a tag that is neither cached nor can be
    downloaded; decided within ``CONNECT_TIMEOUT_S`` (no connection with
    ``HF_HUB_OFFLINE`` set). Returns silently otherwise, or when unsure."""
    wanted = weights_of(argv)
    if wanted is None:
        return
    look = quick_lookup(*wanted, None)
    if look is not None:
        check_access(look)
