"""Episodes per hour for a navigator on a benchmark set (default: the random walk).

    .venv/bin/python benchmarks/bench_episodes.py --benchmark bench/ [--navigator random]
        [--scorer semantic] [--episodes 3]

Runs a fresh evaluation into a temporary directory (first ``--episodes`` per scene) and
prints episodes per hour and seconds per episode. Noisy machines: compare rows of one run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from clipnav.sim import gl


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--benchmark", required=True)
    p.add_argument("--navigator", default="random")
    p.add_argument("--scorer", default="semantic")
    p.add_argument("--episodes", default="3", help="first N episodes per scene")
    a = p.parse_args()
    gl.configure()
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.evaluation.evaluate import jobs_from_benchmark
    from clipnav.tools.perf.throughput import time_evaluation

    jobs = jobs_from_benchmark(Path(a.benchmark), a.episodes)
    rate = time_evaluation(jobs, NavigatorSpec(navigator=a.navigator, scorer=a.scorer))
    n, dt = rate.episodes, rate.wall_s
    print(
        f"{a.navigator} ({a.scorer}): {n} episodes in {dt:.1f} s = "
        f"{rate.episodes_per_hour:,.0f} episodes/hour ({dt / n:.2f} s/episode, "
        "scene loading included)"
    )


if __name__ == "__main__":
    main()
