"""`clipnav doctor`: its parser beside its function (the report is
:mod:`tools.perf.doctor`).

Neither imports the simulator, torch or open_clip at the top, so :func:`tools.cli.main.main`
dispatches `clipnav doctor` through :func:`doctor_parser` without building the whole
parser (whose command modules import them): the report then takes seconds, not ten.
"""

from __future__ import annotations

import argparse
import json

from clipnav.navigator.scorers.clip_weights import DEFAULT_MODEL, DEFAULT_PRETRAINED, GROUNDER_RUN
from clipnav.tools.cli.help import Parser, document


def cmd_doctor(a: argparse.Namespace) -> int:
    from clipnav.tools.perf.doctor import doctor_report, format_doctor

    # the CLIP the default scorer loads, the grounder `clipnav demo` falls back to
    report = doctor_report(DEFAULT_MODEL, DEFAULT_PRETRAINED, GROUNDER_RUN)
    print(json.dumps(report, indent=1) if a.json else format_doctor(report))
    return 0


def add_doctor(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser(
        "doctor",
        help="print versions, CPU, the precision and GL backend clipnav uses here, and "
        "where CLIP weights are looked for (for bug reports)",
    )
    s.add_argument("--json", action="store_true", help="print the report as JSON")
    s.set_defaults(func=cmd_doctor)


def doctor_parser() -> argparse.ArgumentParser:
    """`clipnav` with only its `doctor` command: what `clipnav doctor ...` is parsed with."""
    p = Parser(prog="clipnav")
    add_doctor(p.add_subparsers(dest="command", required=True))
    return document(p)
