"""Milliseconds per decision (``act()``) of CLIP-Nav and the value-map navigator with the
same scorer, on one generated apartment.

    .venv/bin/python benchmarks/bench_navigators.py [--decisions 15] [--threads N]

Scorers: CLIP at ViT-B-32 size with random weights (they time the same as trained ones;
no weights can be downloaded here) and the semantic oracle. Each navigator drives its own
waypoints from the same start; rendering and driving are not timed. The ratio column is
value-map / CLIP-Nav with that scorer. Noisy machines: compare rows of one run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from clipnav.sim import gl

INSTRUCTION = "Go to the kitchen and clean the sink."


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--decisions", type=int, default=15)
    p.add_argument("--threads", type=int, default=None, help="default: auto (capability)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    gl.configure()
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer

    clip = ClipScorer.load(ClipConfig(pretrained=None, threads=a.threads))  # before GL
    import numpy as np
    from clipnav.navigator.base import NavContext, Navigator
    from clipnav.navigator.policies.clip_nav import ClipNav
    from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
    from clipnav.navigator.policies.value_map import ValueMapNavigator
    from clipnav.navigator.scorers.base import GroundingScorer
    from clipnav.navigator.scorers.semantic import SemanticScorer
    from clipnav.sim.apartment import ApartmentConfig, generate_apartment
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene
    from clipnav.sim.types import STOP

    policy = ClipNavConfig(max_steps=a.decisions, ac_threshold=1.0)  # never stops early
    rows: list[tuple[str, float, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        generate_apartment(ApartmentConfig(seed=a.seed), Path(tmp))
        robot = RobotConfig(depth=True, segmentation=True)
        env = NavEnv(load_scene(Path(tmp), robot), EnvConfig(robot=robot))
        start = env.reset(seed=0)[1]["pose"]
        scorers: list[tuple[str, GroundingScorer]] = [
            ("clip ViT-B-32 (random weights)", clip),
            ("semantic oracle", SemanticScorer.from_scene(env.scene)),
        ]
        for label, scorer in scorers:
            times = []
            navigators: list[Navigator] = [
                ClipNav(scorer, policy),
                ValueMapNavigator(scorer, policy),
            ]
            for nav in navigators:
                obs, _ = env.reset(options={"pose": start})
                nav.reset(INSTRUCTION, NavContext(env.navmap, np.random.default_rng(0)))
                spent, n = 0.0, 0
                for _ in range(a.decisions):
                    t0 = time.perf_counter()
                    action, _ = nav.act(obs)
                    spent += time.perf_counter() - t0
                    n += 1
                    if action is STOP:
                        break
                    obs, *_ = env.step(action)
                times.append(1e3 * spent / n)
            rows.append((label, times[0], times[1]))
        env.close()
    import torch  # loaded already, with open_clip

    threads = torch.get_num_threads()
    print(f"ms per act() ({a.decisions} decisions, torch threads {threads}, 4 x 224x224)")
    w = max(len(r[0]) for r in rows)
    print(f"  {'scorer':<{w}}{'clip-nav':>10}{'value-map':>11}{'ratio':>8}")
    for label, cn, vm in rows:
        print(f"  {label:<{w}}{cn:10.1f}{vm:11.1f}{vm / cn:8.2f}")


if __name__ == "__main__":
    main()
