"""`clipnav bench`: how fast this machine runs clipnav, the parser beside the function
(the code lives in :mod:`tools.perf`; `clipnav doctor` is in :mod:`.doctor`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from clipnav.tools.cli.options import Options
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
