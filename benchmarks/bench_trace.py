"""Size and cost of Rerun recordings: a 30-decision random-walk episode, 224x224 cameras.

    .venv/bin/python benchmarks/bench_trace.py [--seed 0 --style A] [--decisions 30]
                                               [--think 0.25]

With ``--seed`` the episode runs in a generated apartment (when ``sim.apartment`` can
generate one), else in a built-in textured 8 x 6 m room with furniture. ``--think`` adds
that many seconds per decision (a CLIP navigator's latency), which changes how rerun
batches chunks. Prints one row per recording setting: file size, size per decision and
the observer's time per decision. The machines are noisy: compare rows of one run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

from clipnav.sim import gl

ROOM_XML = """<mujoco model="bench_room">
  <asset>
    <texture name="wood" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.55 0.38 0.22" rgb2="0.62 0.45 0.28" mark="random" random="0.3"/>
    <texture name="plaster" type="2d" builtin="flat" width="256" height="256"
             rgb1="0.86 0.84 0.8" mark="random" random="0.2" rgb2="0.7 0.7 0.7"/>
    <material name="floor" texture="wood" texrepeat="8 8"/>
    <material name="wall" texture="plaster" texrepeat="4 2"/>
  </asset>
  <worldbody>
    <light pos="0 0 2.6" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="2 1 2.6" dir="0 0 -1" diffuse="0.4 0.4 0.4"/>
    <geom name="room_1/floor" type="box" pos="0 0 -0.05" size="4 3 0.05" material="floor"/>
    <geom name="wall_1/a" type="box" pos="0 3 1.3" size="4 0.05 1.3" material="wall"/>
    <geom name="wall_2/a" type="box" pos="0 -3 1.3" size="4 0.05 1.3" material="wall"/>
    <geom name="wall_3/a" type="box" pos="4 0 1.3" size="0.05 3 1.3" material="wall"/>
    <geom name="wall_4/a" type="box" pos="-4 0 1.3" size="0.05 3 1.3" material="wall"/>
    <geom name="wall_5/a" type="box" pos="0 0.5 1.3" size="0.05 1.2 1.3" material="wall"/>
    <geom name="room_1/ceiling" type="box" pos="0 0 2.65" size="4 3 0.05" contype="0"
          conaffinity="0" rgba="1 1 1 1"/>
    <geom name="obj_1/seat" type="box" pos="2.8 2.2 0.25" size="0.9 0.4 0.25" group="1"
          rgba="0.7 0.1 0.1 1"/>
    <geom name="obj_1/back" type="box" pos="2.8 2.55 0.6" size="0.9 0.08 0.35" group="1"
          rgba="0.6 0.1 0.1 1"/>
    <geom name="obj_2/top" type="box" pos="-2.5 -1.5 0.72" size="0.6 0.4 0.03" group="1"
          rgba="0.45 0.3 0.2 1"/>
    <geom name="obj_3/pot" type="cylinder" pos="-3.4 2.4 0.25" size="0.2 0.25" group="1"
          rgba="0.2 0.5 0.2 1"/>
    <geom name="obj_4/shelf" type="box" pos="3.7 -1.5 0.9" size="0.2 0.6 0.9" group="1"
          rgba="0.3 0.3 0.6 1"/>
  </worldbody>
  <include file="robot.xml"/>
</mujoco>
"""


def room_scene(directory: Path) -> tuple[Any, Any]:
    """The built-in room and one episode in it."""
    from clipnav.sim.geometry import Pose2D
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import Room, SceneMeta, SceneObject, load_scene, write_scene_dir
    from clipnav.tools.episodes.episode import Episode, Goal

    objects = (
        SceneObject("obj_1", "sofa", "room_1", (2.8, 2.3, 0.4), (1.8, 0.8, 0.8)),
        SceneObject("obj_2", "table", "room_1", (-2.5, -1.5, 0.72), (1.2, 0.8, 0.06)),
        SceneObject("obj_3", "plant", "room_1", (-3.4, 2.4, 0.25), (0.4, 0.4, 0.5)),
        SceneObject("obj_4", "bookshelf", "room_1", (3.7, -1.5, 0.9), (0.4, 1.2, 1.8)),
    )
    room = Room("room_1", "living room", "living room", ((-4, -3), (4, -3), (4, 3), (-4, 3)))
    meta = SceneMeta("bench_room", "apartment", ((-4.0, -3.0), (4.0, 3.0)), (room,), objects)
    write_scene_dir(directory, ROOM_XML, meta, RobotConfig())
    goal = Goal("obj_1", "sofa", "room_1", (2.8, 2.3, 0.4), (1.8, 0.8, 0.8), 0.0, 1.5, (2.5, 1.0))
    episode = Episode(
        "bench_0", "bench_room", "val", "walk past the table to the red sofa",
        Pose2D(-3.0, -2.2, 0.0), goal, ((-3.0, -2.2), (-0.5, -2.0), (2.5, 1.0)), 6.5,
    )  # fmt: skip
    return load_scene(directory), episode


def apartment_scene(directory: Path, seed: int, style: str) -> tuple[Any, Any]:
    """A generated apartment and its first episode (or one made up: a random start, the
    first object as the goal, when the generator writes none)."""
    import numpy as np
    from clipnav.sim.env import NavEnv
    from clipnav.sim.geometry import polyline_length
    from clipnav.sim.scene import load_scene
    from clipnav.tools.episodes.benchmark_set import build_scene
    from clipnav.tools.episodes.episode import Episode, Goal

    _, episodes = build_scene(seed, style, directory, episodes=1)
    scene = load_scene(directory)
    if episodes:
        return scene, episodes[0]
    with NavEnv(scene) as env:
        _, info = env.reset(seed=seed)
        start, obj = info["pose"], scene.meta.objects[0]
        point = env.navmap.nearest_free(np.asarray(obj.position[:2]))
        path = env.navmap.shortest_path(start.xy, point)
    goal = Goal(obj.id, obj.category, obj.room_id, obj.position, obj.size, obj.yaw, 1.5,
                (float(point[0]), float(point[1])))  # fmt: skip
    ref = tuple((float(x), float(y)) for x, y in path)
    episode = Episode("bench_0", scene.meta.name, "val", f"go to the {obj.category}", start,
                      goal, ref, polyline_length(path))  # fmt: skip
    return scene, episode


def thinking_walk() -> type:
    """RandomWalk that sleeps ``think`` seconds before each decision (like CLIP would)."""
    from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig

    class Thinking(RandomWalk):
        def __init__(self, config: RandomWalkConfig, think: float) -> None:
            super().__init__(config)
            self.think = think

        def act(self, obs: Any) -> Any:
            if self.think > 0:
                time.sleep(self.think)
            return super().act(obs)

    return Thinking


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seed", type=int, default=None, help="generate an apartment (else a room)")
    p.add_argument("--style", default="A")
    p.add_argument("--decisions", type=int, default=30)
    p.add_argument("--think", type=float, default=0.0, help="seconds per decision")
    a = p.parse_args()
    gl.configure()
    from clipnav.navigator.policies.random_walk import RandomWalkConfig
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.robot import RobotConfig
    from clipnav.tools.evaluation.runner import StepObserver, run_episode
    from clipnav.tools.evaluation.success import SuccessChecker
    from clipnav.tools.viz.recording import RerunObserver

    Thinking = thinking_walk()
    settings: list[tuple[str, dict[str, Any] | None]] = [
        ("no recording", None),
        ("jpeg q85 (default)", {}),
        ("jpeg q70", {"jpeg_quality": 70}),
        ("raw rgb", {"jpeg_quality": None}),
        ("jpeg q85 + depth", {"depth": True}),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        if a.seed is None:
            scene, episode = room_scene(out / "scene")
        else:
            scene, episode = apartment_scene(out / "scene", a.seed, a.style)
        rows: list[tuple[str, int, str, str, str]] = []
        baseline = 0.0
        for label, kwargs in settings:
            robot = RobotConfig(depth=bool(kwargs and kwargs.get("depth")))
            with NavEnv(scene, EnvConfig(robot=robot, max_episode_steps=a.decisions + 1)) as env:
                nav = Thinking(RandomWalkConfig(steps=a.decisions - 1), a.think)
                path = out / f"{len(rows)}.rrd"
                observer: StepObserver = (
                    StepObserver() if kwargs is None else RerunObserver(path, **kwargs)
                )
                t0 = time.perf_counter()
                result = run_episode(
                    env,
                    nav,
                    episode,
                    SuccessChecker(env.scene, env.data),
                    seed=1,
                    observer=observer,
                )
                elapsed = time.perf_counter() - t0
            n = len(result.decisions)
            if kwargs is None:
                baseline = elapsed
                rows.append((label, n, "-", "-", f"{1000 * elapsed / n:.1f} ms"))
                continue
            size = path.stat().st_size
            over = 1000 * (elapsed - baseline) / n
            rows.append(
                (label, n, f"{size / 1e6:.2f} MB", f"{size / n / 1e3:.1f} kB", f"{over:+.1f} ms")
            )
    where = "room" if a.seed is None else f"apartment seed {a.seed} style {a.style}"
    print(f"{where}, 224x224 x 4 cameras, think {a.think} s/decision")
    print(f"{'setting':22s} {'decisions':>9s} {'file':>9s} {'per dec.':>9s} {'time/dec.':>10s}")
    for label, n, file_size, per, t in rows:
        print(f"{label:22s} {n:9d} {file_size:>9s} {per:>9s} {t:>10s}")
    print("time/dec.: the run's time per decision (no recording), or what recording adds to it")


if __name__ == "__main__":
    main()
