"""Episodes per hour for a navigator on a benchmark set (default: the random walk).

    .venv/bin/python benchmarks/bench_episodes.py --benchmark bench/ [--navigator random]
        [--scorer semantic] [--episodes 3]

Runs a fresh evaluation into a temporary directory (first ``--episodes`` per scene) and
prints episodes per hour and seconds per episode. Noisy machines: compare rows of one run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from sim import gl


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--benchmark", required=True)
    p.add_argument("--navigator", default="random")
    p.add_argument("--scorer", default="semantic")
    p.add_argument("--episodes", default="3", help="first N episodes per scene")
    a = p.parse_args()
    gl.configure()
    from navigator.spec import NavigatorSpec
    from tools.evaluation.evaluate import evaluate, jobs_from_benchmark

    jobs = jobs_from_benchmark(Path(a.benchmark), a.episodes)
    spec = NavigatorSpec(navigator=a.navigator, scorer=a.scorer)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        store = evaluate(jobs, spec, Path(tmp), progress=False)
        dt = time.perf_counter() - t0
        n = len(store.records())
    print(
        f"{a.navigator} ({a.scorer}): {n} episodes in {dt:.1f} s = "
        f"{3600 * n / dt:,.0f} episodes/hour ({dt / n:.2f} s/episode, scene loading included)"
    )


if __name__ == "__main__":
    main()
