"""Wall time of a first run without network or cached weights, and of `clipnav doctor`.

    .venv/bin/python benchmarks/bench_first_run.py [--repeats 3]

Runs the installed `clipnav` in processes of their own with an empty home (``HOME``,
``HF_HOME``, ``XDG_CACHE_HOME`` in a temporary folder), ``HF_HUB_OFFLINE`` unset and set:
`run` and `eval` with the default CLIP scorer (they must fail in one line, exit 2, within
5 s) and `doctor` (exit 0, within 10 s). Prints the CPU model and one row per command and
setting: min / median / max wall seconds. Without network the unset rows cost one name
lookup or connection attempt (at most 2 s). The machines are noisy: compare rows of one
run, not runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from clipnav.navigator.scorers.capability import probe_cpu

COMMANDS: dict[str, tuple[list[str], int, str]] = {
    "run --navigator clip-nav": (
        ["run", "--scene", "{d}/scene", "--episode", "e0", "--navigator", "clip-nav"],
        2,
        "clipnav run: error: CLIP weights ",
    ),
    "eval": (
        ["eval", "--scene", "{d}/scene", "--out", "{d}/results"],
        2,
        "clipnav eval: error: CLIP",
    ),
    "doctor": (["doctor"], 0, "versions: "),
}
"""name -> (arguments, expected exit status, how its output starts)."""


def clipnav() -> list[str]:
    script = Path(sys.executable).parent / "clipnav"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "clipnav.tools.cli.main"]


def timed(args: list[str], env: dict[str, str], status: int, start: str) -> float:
    """Wall seconds of one run; RuntimeError when it exits or prints otherwise."""
    t0 = time.perf_counter()
    done = subprocess.run(clipnav() + args, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    out = done.stderr + done.stdout
    if done.returncode != status or not out.startswith(start):
        raise RuntimeError(f"clipnav {' '.join(args)}: exit {done.returncode}: {out[:300]}")
    return wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    print(f"cpu: {probe_cpu().model}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print(f"{'command':<28}{'HF_HUB_OFFLINE':>16}{'min s':>8}{'median s':>10}{'max s':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "scene").mkdir()
        base = {k: v for k, v in os.environ.items() if not k.startswith(("HF_", "HUGGINGFACE_"))}
        base.update(HOME=str(d / "home"), HF_HOME=str(d / "home/hf"), XDG_CACHE_HOME=str(d / "c"))
        for name, (args, status, start) in COMMANDS.items():
            argv = [x.format(d=d) for x in args]
            for offline in (False, True):
                env = {**base, "HF_HUB_OFFLINE": "1"} if offline else base
                walls = [timed(argv, env, status, start) for _ in range(a.repeats)]
                label = "1" if offline else "unset"
                print(
                    f"{name:<28}{label:>16}{min(walls):>8.2f}{statistics.median(walls):>10.2f}"
                    f"{max(walls):>8.2f}"
                )


if __name__ == "__main__":
    main()
