"""Milliseconds per decision, split into rendering, scoring, waypoint choice and control.

    .venv/bin/python benchmarks/bench_decision.py [--decisions 20] [--threads N]
        [--clip-precision auto|fp32|bf16|int8]

Scorers: CLIP at ViT-B-32 size with random weights (they time the same as trained ones;
no weights can be downloaded here) and the semantic oracle. One generated apartment; the
robot follows the policy's own waypoints. Noisy machines: compare rows of one run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from clipnav.navigator.scorers.precision import PRECISIONS
from clipnav.sim import gl


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--decisions", type=int, default=20)
    p.add_argument("--threads", type=int, default=None, help="default: auto (capability)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--clip-precision", default="auto", choices=PRECISIONS)
    a = p.parse_args()
    gl.configure()
    import numpy as np
    from clipnav.navigator.mapping.waypoints import WaypointChooser
    from clipnav.navigator.scorers.base import GroundingScorer
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
    from clipnav.navigator.scorers.semantic import SemanticScorer
    from clipnav.sim.apartment import ApartmentConfig, generate_apartment
    from clipnav.sim.control import drive_to
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        generate_apartment(ApartmentConfig(seed=a.seed), Path(tmp))
        for label in ("clip ViT-B-32 (random weights)", "semantic oracle"):
            semantic = label.startswith("semantic")
            robot = RobotConfig(segmentation=semantic)
            env = NavEnv(load_scene(Path(tmp), robot), EnvConfig(robot=robot))
            env.reset(seed=0)
            scorer: GroundingScorer
            if semantic:
                scorer = SemanticScorer.from_scene(env.scene)
            else:
                scorer = ClipScorer.load(
                    ClipConfig(pretrained=None, threads=a.threads, precision=a.clip_precision)
                )
            chooser = WaypointChooser(env.navmap)
            rng = np.random.default_rng(0)
            phrases = ["go to the kitchen", "clean the sink"]
            t = {"render": 0.0, "score": 0.0, "waypoint": 0.0, "control": 0.0}
            visited: list[tuple[float, float]] = []
            for _ in range(a.decisions):
                t0 = time.perf_counter()
                views = env.rig.render(env.data)
                t1 = time.perf_counter()
                scores = scorer.score(views, phrases)
                t2 = time.perf_counter()
                order = np.argsort(-scores[:, 0] + 1e-3 * rng.random(4))
                wp = None
                for view in order:
                    wp = chooser.best(env.pose, int(view), avoid=visited)
                    if wp is not None:
                        break
                t3 = time.perf_counter()
                if wp is None:
                    visited.clear()
                    continue
                visited.append((env.pose.x, env.pose.y))
                drive_to(env.model, env.data, np.asarray(wp), env.config.control)
                t4 = time.perf_counter()
                for k, dt in zip(t, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                    t[k] += dt
            env.close()
            n = a.decisions
            total = sum(t.values())
            if isinstance(scorer, ClipScorer):
                label = f"{label}, {scorer.precision}"
            rows.append((label, *(1e3 * t[k] / n for k in t), 1e3 * total / n))
    import torch  # loaded already, with open_clip

    threads = torch.get_num_threads()
    print(f"ms per decision ({a.decisions} decisions, torch threads {threads}, 4 x 224x224)")
    header = ("scorer", "render", "score", "waypoint", "control", "total")
    w = max(len(r[0]) for r in rows)
    print(f"  {header[0]:<{w}}" + "".join(f"{h:>10}" for h in header[1:]))
    for r in rows:
        print(f"  {r[0]:<{w}}" + "".join(f"{v:10.1f}" for v in r[1:]))


if __name__ == "__main__":
    main()
