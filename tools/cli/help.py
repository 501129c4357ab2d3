"""How `clipnav` helps and complains: every subcommand's description and example, every
option's default and choices in its help, and one-line errors that suggest the nearest
valid value.

:class:`Parser` is the parser class of `clipnav` and (argparse passes it on) of every
subcommand: a bad choice, a missing argument or an unknown option is one line on stderr,
exit status 2, with "did you mean ..." where a valid value is close. :func:`document` gives
every subcommand its description and example (:data:`COMMANDS`) and every option's help
its default and choices.
"""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

COMMANDS: dict[str, tuple[str, str]] = {
    "apartment": (
        "Build a procedural apartment scene directory and, with --episodes K, K REVERIE-style "
        "episodes.",
        "clipnav apartment --seed 0 --episodes 3 --out scenes/apartment_A_0000",
    ),
    "render": (
        "Render the four views and a map in metres at a pose (YAW radians or 90deg) or an "
        "episode's start.",
        "clipnav render --scene scenes/apartment_A_0000 --episode apartment_A_0000_000 --out "
        "views.png",
    ),
    "run": (
        "Run one episode: its breakdown, one row per decision, the metrics and the outcome in "
        "words.",
        "clipnav run --scene scenes/apartment_A_0000 --episode apartment_A_0000_000 --scorer "
        "semantic",
    ),
    "eval": (
        "Evaluate a navigator over many episodes (resumable): tables, summary.json, "
        "summary.md, plots.",
        "clipnav eval --scene scenes/apartment_A_0000 --scorer semantic --episodes 2 --out "
        "results/quick",
    ),
    "bench": (
        "Time rendering, CLIP and decisions against bare MuJoCo / open_clip loops; episodes "
        "per hour.",
        "clipnav bench --out bench.json",
    ),
    "summarize": (
        "Compare results directories side by side, labelled with navigator, scorer and grounder.",
        "clipnav summarize results/random results/seq-clip-nav",
    ),
    "benchmark-build": (
        "Build the fixed seen/unseen apartment benchmark, or a benchmark of existing scenes.",
        "clipnav benchmark-build --out bench",
    ),
    "replay": (
        "Open a Rerun recording in the viewer (bound to 127.0.0.1), or check it and print how to.",
        "clipnav replay out/demo/apartment_A_0000_000.rrd",
    ),
    "demo": (
        "Build the default apartment if missing and run one Seq CLIP-Nav episode, recorded "
        "and drawn.",
        "clipnav demo",
    ),
    "doctor": (
        "Print versions, CPU features, the precision auto picks, the GL backend, where CLIP "
        "weights are.",
        "clipnav doctor",
    ),
    "import": (
        "Convert a scan mesh (Matterport OBJ, HM3D GLB, OBJ/GLB/PLY/DAE) into a scene directory.",
        "clipnav import scan.glb --out scenes/my_scan",
    ),
    "episodes": (
        "Make REVERIE-style episodes for a scene, or import REVERIE / R2R-CE episodes.",
        "clipnav episodes make --scene scenes/my_scan --count 20",
    ),
    "episodes make": (
        "REVERIE-style episodes, true by construction, for any scene with rooms and objects.",
        "clipnav episodes make --scene scenes/my_scan --count 20 --generic-activities",
    ),
    "episodes import": (
        "Convert REVERIE or R2R-CE episodes of one Matterport scan to an episodes file.",
        "clipnav episodes import --reverie REVERIE_val_seen.json --connectivity connectivity/ "
        "--scan ac26ZMwG7aT --out episodes.json",
    ),
    "breakdown": (
        "Break one instruction down as the navigators do: NC, AC, keyphrases and hints.",
        'clipnav breakdown "Go to the bathroom inside the second bedroom and clean the sink"',
    ),
    "breakdown-report": (
        "Measure the instruction breakdown on a REVERIE or R2R-CE file: landmarks, order, hints.",
        "clipnav breakdown-report --reverie tests/data/instructions_ac26ZMwG7aT.json",
    ),
    "grounding-data": (
        "Render views with labels, captions and surface classes into grounder data (resumable).",
        "clipnav grounding-data --apartments A:1000-1055 --out out/grounding-data",
    ),
    "grounding-train": (
        "Train an open_clip grounder contrastively on grounding data (resumable).",
        "clipnav grounding-train --data out/grounding-data --out out/grounder --steps 3118",
    ),
    "grounding-eval": (
        "ROC AUC and four-view top-1 per phrase type: a grounder run, untrained, the oracle.",
        "clipnav grounding-eval --model out/grounder --data out/bench-data --out out/eval",
    ),
    "grounding-calibrate": (
        "Choose a grounder run's navigation thresholds on seen-style scenes it was not trained on.",
        "clipnav grounding-calibrate --model out/grounder --data out/calib-data",
    ),
}
"""Subcommand (nested ones as ``"episodes make"``) -> (description, example)."""


def _default_text(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, list | tuple):
        return ", ".join(map(str, value)) or "none"
    return str(value)


def option_help(action: argparse.Action) -> str | None:
    """``action``'s help ending with its default and, where the metavar hides them, its
    choices; a help text that names its default already (contains "default") keeps it."""
    text = action.help or ""
    if text == argparse.SUPPRESS or isinstance(action, argparse._SubParsersAction):
        return action.help
    extra = []
    if action.choices is not None and action.metavar is not None:
        extra.append("choices: " + ", ".join(map(str, action.choices)))
    shows_default = action.default is not argparse.SUPPRESS and not action.required
    if action.option_strings and action.nargs != 0 and "default" not in text and shows_default:
        extra.append(f"default: {_default_text(action.default)}")
    if not extra:
        return action.help
    tail = "; ".join(extra).replace("%", "%%")
    return f"{text} ({tail})" if text else tail


def suggest(value: str, valid: Sequence[str]) -> str | None:
    """The valid value nearest ``value`` (difflib), or None when none is close."""
    close = difflib.get_close_matches(value, list(valid), n=1, cutoff=0.5)
    return close[0] if close else None


def _choices_text(choices: Sequence[Any]) -> str:
    return ", ".join(map(str, choices))


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and suggest the nearest
    valid choice, subcommand or option."""

    def error(self, message: str) -> NoReturn:
        line = " ".join(message.split())
        if line.endswith("expected one argument"):
            line += " (a value that starts with '-' is written --option=VALUE)"
        self.exit(2, f"{self.prog}: error: {line} (see `{self.prog} --help`)\n")

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        if action.choices is None or value in action.choices:
            return
        valid = [str(c) for c in action.choices]
        near = suggest(str(value), valid)
        hint = f"; did you mean {near!r}?" if near is not None else ";"
        if isinstance(action, argparse._SubParsersAction):
            what, action_named = "unknown command", None
        else:
            what, action_named = "invalid choice", action
        raise argparse.ArgumentError(
            action_named, f"{what} {value!r}{hint} (choose from {_choices_text(valid)})"
        )

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            parser = chosen_parser(self, ns)
            options = [o for a in parser._actions for o in a.option_strings]
            parts = []
            for token in extras:
                near = suggest(token.split("=", 1)[0], options) if token.startswith("-") else None
                parts.append(f"{token} (did you mean {near}?)" if near else token)
            parser.error(f"unrecognized arguments: {' '.join(parts)}")
        return ns


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:  # type: ignore[type-arg]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def chosen_parser(
    parser: argparse.ArgumentParser, ns: argparse.Namespace
) -> argparse.ArgumentParser:
    """The (sub)parser of the command ``ns`` was parsed for (``clipnav episodes make``: the
    ``make`` parser)."""
    while (sub := _subparsers(parser)) is not None:
        name = getattr(ns, sub.dest, None)
        if name not in sub.choices:
            break
        parser = sub.choices[name]
    return parser


def subcommands(
    parser: argparse.ArgumentParser, prefix: str = ""
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    """Every subcommand as ``("episodes make", parser)``, depth first."""
    sub = _subparsers(parser)
    if sub is None:
        return
    for name, child in sub.choices.items():
        full = f"{prefix}{name}"
        yield full, child
        yield from subcommands(child, full + " ")


def document(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Give every subcommand its description and example from :data:`COMMANDS` (else its
    one-line help), and every option's help its default and choices (:func:`option_help`).
    Call it once, after every option and ``set_defaults``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    helps = _one_line_helps(parser)
    for name, child in subcommands(parser):
        child.formatter_class = argparse.RawDescriptionHelpFormatter
        for action in child._actions:
            action.help = option_help(action)
        description, example = COMMANDS.get(name, (helps.get(name), None))
        if child.description is None:
            child.description = description
        if child.epilog is None and example is not None:
            child.epilog = f"example:\n  {example}"
    return parser


def _one_line_helps(parser: argparse.ArgumentParser, prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    sub = _subparsers(parser)
    if sub is None:
        return out
    for choice in sub._choices_actions:
        out[f"{prefix}{choice.dest}"] = str(choice.help)
    for name, child in sub.choices.items():
        out.update(_one_line_helps(child, f"{prefix}{name} "))
    return out
