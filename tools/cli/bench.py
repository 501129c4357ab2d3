"""`clipnav bench` and `clipnav doctor`: what this machine does and offers, the parsers
beside the functions (the code lives in :mod:`tools.perf`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from clipnav.navigator.spec import NavigatorSpec
from clipnav.tools.cli.demo import DEFAULT_GROUNDER
from clipnav.tools.cli.options import Options
from clipnav.tools.perf.doctor import doctor_report, format_doctor
from clipnav.tools.perf.floors import BenchConfig
from clipnav.tools.perf.report import bench_command

BENCH = Options(
    BenchConfig, ("clip_model", "clip_pretrained"), metavars={"clip_pretrained": "PATH"}
)


def cmd_bench(a: argparse.Namespace) -> int:
    return bench_command(Path(a.out) if a.out else None, BENCH.build(a))


def add_bench(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("bench", help="time rendering, CLIP and decisions against their floors")
    s.add_argument("--out", default=None, help="also write the results to FILE.json")
    BENCH.add(s)
    s.set_defaults(func=cmd_bench)


def cmd_doctor(a: argparse.Namespace) -> int:
    spec = NavigatorSpec()  # the defaults: which CLIP the default scorer loads
    report = doctor_report(spec.clip_model, spec.clip_pretrained, DEFAULT_GROUNDER)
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
