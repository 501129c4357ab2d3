"""`clipnav bench` rows: the decision loop's costs measured side by side with their floors.

Each row times clipnav's path and the bare library call it wraps, interleaved in one
run on the same inputs (machines are noisy: compare the ratios, not absolute times):

- render: ``CameraRig.render`` (4 cameras) vs a bare ``mujoco.Renderer`` loop at the same
  settings (target: within 1.2x);
- clip: ``ClipScorer.score`` on 4 views never seen before vs open_clip ``encode_image``
  on the same batch, already preprocessed (target: within 1.1x);
- decision: ``ClipNav.act`` plus the render that precedes it vs render + ``encode_image``
  alone (target: overhead under 15%);
- episodes: Seq CLIP-Nav episodes per hour, serial and with worker processes;
- memory: resident memory of one worker after N1 and after N2 episodes (target: within
  10%), with the semantic oracle so that it finishes in minutes.

CLIP is a ViT-B-32 with random weights (no weights can be downloaded here; they time the
same as trained ones), on an apartment generated on the fly.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.navigator.scorers.capability import usable_cpus
from clipnav.navigator.scorers.precision import PRECISIONS, Precision
from clipnav.sim.errors import ConfigError

TARGETS = {"render": 1.2, "clip": 1.1, "decision": 0.15, "memory": 0.10}
INSTRUCTION = "Go to the kitchen and clean the sink next to the window."


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of one bench run.

    clip_model: open_clip architecture or model-config JSON path (random weights).
    width, height: render size, pixels. threads: torch CPU threads for the in-process rows.
    repeats: timed pairs per row (times are medians, ratios medians of paired ratios).
    episodes, episode_steps: Seq CLIP-Nav episodes and their decision budget for the
    episodes-per-hour rows, run serially (1 and ``workers`` threads) and on ``workers``
    processes (1 thread each); ``workers`` None: the CPUs this process may use
    (:func:`~navigator.scorers.capability.usable_cpus`, :attr:`worker_count`).
    precision_episodes: Seq CLIP-Nav episodes of the per-precision rows (serial, ``workers``
    threads): enough that loading the model (~2 s) is not most of the wall time.
    memory_episodes: (N1, N2) episodes after which resident memory is read.
    precisions: CLIP precisions of the per-precision rows (:mod:`tools.perf.precision`).
    precision_renders: four-view renders of the precision rows' cosine and agreement.
    The floor rows (render, clip, decision) run CLIP at fp32, as the bare floor does.
    """

    clip_model: str = "ViT-B-32"
    """open_clip architecture or model-config JSON path"""
    clip_pretrained: str | None = None
    """CLIP weights for every row: a checkpoint file (e.g. a trained grounder); none: random
    weights, which time the same"""
    width: int = 224
    height: int = 224
    threads: int = 1
    repeats: int = 16
    episodes: int = 4
    episode_steps: int = 8
    precision_episodes: int = 16
    workers: int | None = None
    memory_episodes: tuple[int, int] = (20, 200)
    seed: int = 0
    precisions: tuple[Precision, ...] = ("fp32", "bf16", "int8")
    precision_renders: int = 40

    def __post_init__(self) -> None:
        bad = [p for p in self.precisions if p not in PRECISIONS[1:]]
        if bad or "fp32" not in self.precisions:
            raise ConfigError(
                f"precisions must include 'fp32' (the floor) and be from {PRECISIONS[1:]}, "
                f"got {self.precisions}"
            )
        if self.precision_renders < 1:
            raise ConfigError(f"precision_renders must be >= 1, got {self.precision_renders}")
        if min(self.width, self.height, self.threads, self.repeats) < 1:
            raise ConfigError("width, height, threads and repeats must be >= 1")
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"workers must be None or >= 1, got {self.workers}")
        if min(self.episodes, self.episode_steps, self.precision_episodes) < 1:
            raise ConfigError(
                "episodes, episode_steps and precision_episodes must be >= 1, got "
                f"{self.episodes}, {self.episode_steps}, {self.precision_episodes}"
            )
        n1, n2 = self.memory_episodes
        if not 1 <= n1 < n2:
            raise ConfigError(f"memory_episodes must be (N1, N2) with 1 <= N1 < N2, got {n1, n2}")

    @property
    def worker_count(self) -> int:
        """``workers``, or this machine's usable CPUs when it is None."""
        return self.workers if self.workers is not None else usable_cpus()[0]


def _ms(samples: list[float]) -> float:
    return 1e3 * statistics.median(samples)


def _paired_ratio(a: list[float], b: list[float]) -> float:
    """Median of a[i] / b[i]: each pair ran back to back, under the same background load."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def _interleaved(
    n: int, a: Callable[[int], object], b: Callable[[int], object]
) -> tuple[list[float], list[float]]:
    """Seconds of ``a(i)`` and ``b(i)`` for i in 1..n, alternating which goes first,
    after one untimed warm-up of each with i = 0 (so callers prepare n + 1 inputs)."""
    a(0), b(0)
    ta: list[float] = []
    tb: list[float] = []
    for i in range(1, n + 1):
        order = ((a, ta), (b, tb)) if i % 2 else ((b, tb), (a, ta))
        for fn, out in order:
            t0 = time.perf_counter()
            fn(i)
            out.append(time.perf_counter() - t0)
    return ta, tb


def _poses(env: Any, n: int, seed: int) -> list[Any]:
    """n navigable poses with random yaw (distinct, so no two renders are alike)."""
    from clipnav.sim.geometry import Pose2D

    rng = np.random.default_rng(seed)
    pts = env.navmap.free_points()
    idx = rng.choice(len(pts), size=n, replace=len(pts) < n)
    return [Pose2D(float(pts[i, 0]), float(pts[i, 1]), float(rng.uniform(-math.pi, math.pi)))
            for i in idx]  # fmt: skip


def open_bench_env(scene_dir: Path, cfg: BenchConfig) -> Any:
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene

    robot = RobotConfig(width=cfg.width, height=cfg.height)
    return NavEnv(load_scene(scene_dir, robot), EnvConfig(robot=robot))


def load_scorer(cfg: BenchConfig) -> Any:
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer

    return ClipScorer.load(
        ClipConfig(
            model_name=cfg.clip_model,
            pretrained=cfg.clip_pretrained,
            threads=cfg.threads,
            precision="fp32",  # the floors are bare fp32 open_clip
        )
    )


def bench_render(env: Any, cfg: BenchConfig) -> dict[str, Any]:
    """CameraRig.render vs a bare mujoco.Renderer loop; and whether re-renders repeat."""
    import mujoco
    from clipnav.navigator.mapping.waypoints import WaypointChooser
    from clipnav.sim.control import drive_to

    model, data, rig = env.model, env.data, env.rig
    bare = mujoco.Renderer(model, cfg.height, cfg.width)
    option = mujoco.MjvOption()
    option.geomgroup[3] = 1  # the rig draws decoration too
    buf = np.empty((len(rig.camera_ids), cfg.height, cfg.width, 3), np.uint8)

    def ours(i: int) -> None:
        rig.render(data)

    def floor(i: int) -> None:
        for k, cam in enumerate(rig.camera_ids):
            bare.update_scene(data, camera=cam, scene_option=option)
            bare.render(out=buf[k])

    a: list[float] = []
    b: list[float] = []
    poses = _poses(env, 4, cfg.seed)
    for pose in poses:
        env.handles.set_pose(model, data, pose)
        ta, tb = _interleaved(cfg.repeats, ours, floor)
        a, b = a + ta, b + tb
    # re-rendering a pose gives the same bytes (so the CLIP image cache can hit) ...
    first = env.teleport(poses[0]).views.rgb
    env.teleport(poses[1])
    again = env.teleport(poses[0]).views.rgb
    # ... but driving away and back to a node (as Seq CLIP-Nav backtracks) arrives
    # within the controller's tolerance, not at the same pose
    env.reset(seed=cfg.seed, options={"pose": poses[0]})
    start = env.pose
    chooser = WaypointChooser(env.navmap)
    wp = next((w for v in range(4) if (w := chooser.best(start, v)) is not None), None)
    if wp is not None:
        drive_to(model, data, np.asarray(wp), env.config.control)
        drive_to(model, data, start.xy, env.config.control)
    back = env.pose
    driven = rig.render(data).rgb
    bare.close()
    yaw_off = abs(math.degrees(math.remainder(back.yaw - start.yaw, 2 * math.pi)))
    return {
        "clipnav_ms": _ms(a),
        "bare_ms": _ms(b),
        "ratio": _paired_ratio(a, b),
        "target": TARGETS["render"],
        "revisit_bit_identical": bool(np.array_equal(first, again)),
        "driven_return_bit_identical": bool(np.array_equal(first, driven)),
        "driven_return_offset_m": float(np.hypot(back.x - start.x, back.y - start.y)),
        "driven_return_yaw_deg": yaw_off,
    }


def bench_clip(scorer: Any, cfg: BenchConfig) -> dict[str, Any]:
    """ClipScorer.score (all four views cache misses) vs bare encode_image."""
    import torch

    h, w = scorer.image_size
    rng = np.random.default_rng(cfg.seed)
    batches = [rng.integers(0, 256, (4, h, w, 3), dtype=np.uint8) for _ in range(cfg.repeats + 1)]
    ready = [scorer.preprocess(b) for b in batches]  # [4, 3, h, w] each
    phrases = ["the kitchen sink", "clean the sink"]
    from clipnav.sim.types import Views

    def ours(i: int) -> None:
        scorer.score(Views(rgb=batches[i]), phrases)

    def floor(i: int) -> None:
        with torch.inference_mode():
            scorer.model.encode_image(ready[i], normalize=True)

    scorer.begin_episode()
    before = scorer.cache_stats.image_hits
    a, b = _interleaved(cfg.repeats, ours, floor)
    hits = scorer.cache_stats.image_hits - before
    prep: list[float] = []
    for bt in batches:
        t0 = time.perf_counter()
        scorer.preprocess(bt, reuse_buffer=True)
        prep.append(time.perf_counter() - t0)
    return {
        "score_ms": _ms(a),
        "encode_ms": _ms(b),
        "preprocess_ms": _ms(prep),
        "ratio": _paired_ratio(a, b),
        "target": TARGETS["clip"],
        "image_cache_hits": hits,  # distinct images: 0 expected
    }


def bench_decision(env: Any, scorer: Any, cfg: BenchConfig) -> dict[str, Any]:
    """A whole decision (render + ClipNav.act) vs render + encode_image of the views."""
    import torch
    from clipnav.navigator.base import NavContext
    from clipnav.navigator.policies.clip_nav import ClipNav
    from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
    from clipnav.sim.types import Observation

    nav = ClipNav(scorer, ClipNavConfig(max_steps=10 * cfg.repeats + 10, sequence=True))
    nav.reset(INSTRUCTION, NavContext(env.navmap, np.random.default_rng(cfg.seed)))
    poses = _poses(env, cfg.repeats + 1, cfg.seed + 1)
    model, data, rig = env.model, env.data, env.rig
    ours: list[float] = []
    floor: list[float] = []
    for i, pose in enumerate(poses):
        env.handles.set_pose(model, data, pose)
        for which in ("ours", "floor") if i % 2 else ("floor", "ours"):
            if which == "ours":
                t0 = time.perf_counter()
                nav.act(Observation(views=rig.render(data), pose=env.pose))
                dt = time.perf_counter() - t0
            else:
                t0 = time.perf_counter()
                rgb = rig.render(data).rgb
                t1 = time.perf_counter()
                x = scorer.preprocess(rgb)  # outside the floor
                t2 = time.perf_counter()
                with torch.inference_mode():
                    scorer.model.encode_image(x, normalize=True)
                dt = (t1 - t0) + (time.perf_counter() - t2)
            if i > 0:  # pose 0 warms up
                (ours if which == "ours" else floor).append(dt)
    return {
        "decision_ms": _ms(ours),
        "floor_ms": _ms(floor),
        "overhead": _paired_ratio(ours, floor) - 1.0,
        "target": TARGETS["decision"],
    }
