"""Four-camera render steps per second and physics steps per second for an apartment.

    .venv/bin/python benchmarks/bench_world.py [--seed 0] [--style A] [--steps 200]

Prints a table. The machines are noisy: compare rows of one run, not runs.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from clipnav.sim import gl


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--style", default="A")
    p.add_argument("--steps", type=int, default=200)
    a = p.parse_args()
    backend = gl.configure()
    import mujoco
    import numpy as np
    from clipnav.sim.apartment import ApartmentConfig, generate_apartment
    from clipnav.sim.render import CameraRig, RenderConfig
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        generate_apartment(ApartmentConfig(seed=a.seed, style=a.style), Path(tmp))
        t_gen = time.perf_counter() - t0
        rows = [("generate apartment", f"{t_gen:.2f} s", "")]
        for label, robot, fast in [
            ("render rgb 224x224, fast", RobotConfig(), True),
            ("render rgb 224x224, default quality", RobotConfig(), False),
            ("render rgb+depth, fast", RobotConfig(depth=True), True),
            ("render rgb+segmentation, fast", RobotConfig(segmentation=True), True),
        ]:
            scene = load_scene(Path(tmp), robot)
            data = mujoco.MjData(scene.model)
            mujoco.mj_forward(scene.model, data)
            rig = CameraRig(scene.model, robot, RenderConfig(fast=fast))
            n = a.steps if fast else max(10, a.steps // 10)
            rig.render(data)
            t0 = time.perf_counter()
            for i in range(n):
                data.qpos[2] = 0.01 * i  # turn a little so every frame differs
                mujoco.mj_forward(scene.model, data)
                rig.render(data)
            dt = (time.perf_counter() - t0) / n
            rig.close()
            rows.append((label, f"{1.0 / dt:.1f} steps/s", f"{dt * 1e3:.1f} ms/step"))
        scene = load_scene(Path(tmp))
        data = mujoco.MjData(scene.model)
        data.ctrl[:] = np.array([0.3, 0.0, 0.2])
        n = 20000
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(scene.model, data)
        dt = (time.perf_counter() - t0) / n
        rows.append(("physics mj_step", f"{1.0 / dt:,.0f} steps/s", f"{dt * 1e6:.1f} us/step"))
        m = scene.model
        rows.append(("scene size", f"{m.ngeom} geoms", f"{m.nmesh} meshes, {m.ntex} textures"))
    print(f"clipnav world benchmark (MUJOCO_GL={backend}, seed {a.seed}, style {a.style})")
    w = max(len(r[0]) for r in rows)
    for r in rows:
        print(f"  {r[0]:<{w}}  {r[1]:>18}  {r[2]}")


if __name__ == "__main__":
    main()
