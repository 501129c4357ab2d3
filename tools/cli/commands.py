"""The `clipnav` parser: every command, in the order ``clipnav --help`` lists them.

Imported by :func:`tools.cli.main.main` after the GL backend is chosen (MuJoCo reads
``MUJOCO_GL`` at import), so the command modules import what they use at their top. Each
command's parser and function sit side by side in the module of its concern:
:mod:`.scenes`, :mod:`.runs`, :mod:`.episodes`, :mod:`.bench`, :mod:`.grounding`.
Options that configure a component come from its config dataclass (:mod:`.options`);
options that only a command uses are ``add_argument`` calls there.
"""

from __future__ import annotations

import argparse
from importlib.metadata import PackageNotFoundError, version

from clipnav.tools.cli.bench import add_bench
from clipnav.tools.cli.doctor import add_doctor
from clipnav.tools.cli.episodes import add_breakdown, add_breakdown_report, add_episodes
from clipnav.tools.cli.grounding import add_grounding_commands
from clipnav.tools.cli.help import Parser, document
from clipnav.tools.cli.navigator_args import navigator_spec
from clipnav.tools.cli.runs import add_demo, add_eval, add_replay, add_run, add_summarize
from clipnav.tools.cli.scenes import add_apartment, add_benchmark_build, add_import, add_render

__all__ = ["build_parser", "navigator_spec"]


def _version() -> str:
    try:
        return version("clipnav")
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="clipnav",
        description="CLIP-Nav in a MuJoCo continuous simulator: build apartments or import "
        "scans, run navigators, evaluate, record and replay.",
    )
    p.add_argument("--version", action="version", version=f"clipnav {_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    add_apartment(sub)
    add_render(sub)
    add_run(sub)
    add_eval(sub)
    add_bench(sub)
    add_doctor(sub)
    add_summarize(sub)
    add_benchmark_build(sub)
    add_replay(sub)
    add_demo(sub)
    add_import(sub)
    add_episodes(sub)
    add_breakdown(sub)
    add_breakdown_report(sub)
    add_grounding_commands(sub)
    return document(p)
