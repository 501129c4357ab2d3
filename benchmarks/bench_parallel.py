"""Episodes per hour against the number of local worker processes.

    .venv/bin/python benchmarks/bench_parallel.py [--benchmark bench/ | --scene DIR]
        [--workers 1 2 4] [--navigator seq-clip-nav] [--scorer semantic] [--episodes 4]
        [--max-steps 8]

Runs the same episodes once per worker count (1 = the serial loop in this process), each
into a fresh temporary results directory, and prints wall-clock episodes per hour (worker
start and model loading included) and the speed-up over the first row. With
``--scorer clip`` the model is a ViT-B-32 with random weights (they time the same).
Noisy machines: compare rows of one run. Without --benchmark or --scene, a style-A
apartment is generated.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from clipnav.sim import gl


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--benchmark", default=None)
    src.add_argument("--scene", default=None)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--navigator", default="seq-clip-nav")
    p.add_argument("--scorer", default="semantic", choices=("semantic", "clip"))
    p.add_argument("--episodes", type=int, default=4, help="first N per scene")
    p.add_argument("--max-steps", type=int, default=8)
    a = p.parse_args()
    gl.configure()
    if a.scorer == "clip":
        import open_clip  # noqa: F401 - before any GL context (see tools.evaluation.prepare.prepare_episode)
    from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.evaluation.evaluate import jobs_from_benchmark, jobs_from_scenes
    from clipnav.tools.evaluation.tasks import ParallelConfig
    from clipnav.tools.perf.throughput import time_evaluation

    spec = NavigatorSpec(
        navigator=a.navigator,
        scorer=a.scorer,
        clip_pretrained=None,  # random weights: timing only
        random_steps=a.max_steps,
        clipnav=ClipNavConfig(max_steps=a.max_steps),
    )
    with tempfile.TemporaryDirectory() as tmp:
        if a.benchmark:
            jobs = jobs_from_benchmark(Path(a.benchmark), str(a.episodes))
        else:
            scene = Path(a.scene) if a.scene else Path(tmp) / "apartment"
            if not a.scene:
                from clipnav.tools.episodes.benchmark_set import build_scene

                build_scene(0, "A", scene, episodes=a.episodes)
            jobs = jobs_from_scenes([scene], str(a.episodes))
        n = sum(len(j.episodes) for j in jobs)
        base = None
        print(f"{a.navigator} ({a.scorer}), {n} episodes, max {a.max_steps} decisions")
        for w in a.workers:
            rate = time_evaluation(jobs, spec, ParallelConfig(workers=w))
            eph = rate.episodes_per_hour
            base = base or eph
            counts = {"ok": rate.ok, "failed": rate.failed}
            print(
                f"  workers {w:2d}: {eph:8,.0f} episodes/hour  {rate.wall_s:6.1f} s  "
                f"x{eph / base:.2f}  {counts}"
            )


if __name__ == "__main__":
    main()
