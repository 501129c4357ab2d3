"""Episodes per hour: one timed evaluation (what `clipnav bench` and the scripts in
benchmarks/ all measure), and the bench rows built on it; memory over many episodes."""

from __future__ import annotations

import gc
import statistics
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.precision import Precision
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.tools.episodes.episode import SceneJob, load_episodes
from clipnav.tools.evaluation.evaluate import evaluate, jobs_from_scenes
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, episode_seed
from clipnav.tools.evaluation.worker import EpisodeWorker
from clipnav.tools.perf.floors import TARGETS, BenchConfig


@dataclass(frozen=True)
class EpisodeRate:
    """One timed evaluation: wall seconds include model loading and worker start;
    ``episode_s_mean`` is the mean of the episodes' own ``total_s`` (start-up excluded)."""

    episodes: int
    ok: int
    failed: int
    wall_s: float
    episode_s_mean: float

    @property
    def episodes_per_hour(self) -> float:
        return 3600.0 * self.episodes / self.wall_s

    def steady_episodes_per_hour(self, workers: int) -> float:
        """``workers`` / mean seconds per episode, per hour."""
        return 3600.0 * workers / self.episode_s_mean


def time_evaluation(
    jobs: Sequence[SceneJob], spec: NavigatorSpec, parallel: ParallelConfig = ParallelConfig()
) -> EpisodeRate:
    """Evaluate ``jobs`` into a fresh temporary results directory, timed."""
    n = sum(len(j.episodes) for j in jobs)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        store = evaluate(jobs, spec, Path(tmp), progress=False, parallel=parallel)
        wall = time.perf_counter() - t0
        per_ep = [r["timings"]["total_s"] for r in store.ok_records()]
        counts = store.counts()
    mean = statistics.mean(per_ep) if per_ep else float("nan")
    return EpisodeRate(n, counts["ok"], counts["failed"], wall, mean)


def _clip_spec(cfg: BenchConfig, threads: int, precision: Precision = "auto") -> NavigatorSpec:
    return NavigatorSpec(
        navigator="seq-clip-nav",
        scorer="clip",
        clip_model=cfg.clip_model,
        clip_pretrained=cfg.clip_pretrained,  # None: random weights, timing only
        clip_threads=threads,
        clip_precision=precision,
        clipnav=ClipNavConfig(max_steps=cfg.episode_steps, sequence=True),
    )


def _row(rate: EpisodeRate, threads: int, workers: int) -> dict[str, Any]:
    return {
        "episodes": rate.episodes,
        "ok": rate.ok,
        "threads": threads,
        "wall_s": rate.wall_s,
        "episodes_per_hour": rate.episodes_per_hour,
        "episode_s_mean": rate.episode_s_mean,
        "steady_episodes_per_hour": rate.steady_episodes_per_hour(workers),
    }


def bench_episodes(scene_dir: Path, cfg: BenchConfig) -> dict[str, Any]:
    """Seq CLIP-Nav episodes per hour: serial with 1 and with ``workers`` torch threads,
    and on ``workers`` processes (1 thread each). Wall time includes model loading and
    worker start; "steady" is workers / mean seconds per episode (start-up excluded)."""
    jobs = jobs_from_scenes([scene_dir], str(cfg.episodes))
    n = cfg.worker_count
    runs = [(f"serial_{t}_thread{'s' * (t > 1)}", t, ParallelConfig()) for t in {1, n}]
    if n > 1:
        runs.append((f"{n}_workers", 1, ParallelConfig(workers=n)))
    rows: dict[str, Any] = {}
    for label, threads, parallel in sorted(runs, key=lambda r: (r[2].backend != "serial", r[1])):
        rate = time_evaluation(jobs, _clip_spec(cfg, threads), parallel)
        rows[label] = _row(rate, threads, parallel.workers or 1)
    if n > 1:
        par = rows[f"{n}_workers"]
        serial = [r for k, r in rows.items() if k.startswith("serial")]
        rows["speedup"] = {
            "wall": par["episodes_per_hour"] / max(r["episodes_per_hour"] for r in serial),
            "steady": par["steady_episodes_per_hour"]
            / max(r["steady_episodes_per_hour"] for r in serial),
        }
    return rows


def bench_episodes_by_precision(scene_dir: Path, cfg: BenchConfig) -> dict[str, Any]:
    """Seq CLIP-Nav episodes per hour per CLIP precision, serial with ``workers`` torch
    threads (the episodes rows' fastest serial setting), ``precision_episodes`` each, in one
    run: ratios to fp32."""
    jobs = jobs_from_scenes([scene_dir], str(cfg.precision_episodes))
    rows: dict[str, Any] = {}
    n = cfg.worker_count
    for p in cfg.precisions:
        rate = time_evaluation(jobs, _clip_spec(cfg, n, p))
        rows[p] = _row(rate, n, 1)
    fp32 = rows["fp32"]
    for row in rows.values():
        row["wall_vs_fp32"] = row["episodes_per_hour"] / fp32["episodes_per_hour"]
        row["steady_vs_fp32"] = row["steady_episodes_per_hour"] / fp32["steady_episodes_per_hour"]
    return rows


def bench_memory(scene_dir: Path, cfg: BenchConfig) -> dict[str, Any]:
    """Resident memory of one EpisodeWorker after N1 and N2 episodes (semantic oracle)."""
    import psutil

    spec = NavigatorSpec(
        navigator="seq-clip-nav",
        scorer="semantic",
        clipnav=ClipNavConfig(max_steps=cfg.episode_steps, sequence=True),
    )
    worker = EpisodeWorker(NavigatorFactory(spec))
    episodes = load_episodes(Path(scene_dir) / "episodes.json")
    proc = psutil.Process()
    rss: list[float] = []
    statuses = {"ok": 0, "failed": 0}
    n1, n2 = cfg.memory_episodes
    t0 = time.perf_counter()
    try:
        for i in range(n2):
            e = episodes[i % len(episodes)]
            e = replace(e, id=f"{e.id}.{i}")
            record = worker.run(
                EpisodeTask(Path(scene_dir), e, episode_seed(cfg.seed, e.scene, e.id))
            )
            statuses[record.status] += 1
            if i + 1 in (n1, n2):
                gc.collect()
                rss.append(proc.memory_info().rss / 2**20)
    finally:
        worker.close()
    return {
        "navigator": "seq-clip-nav, semantic oracle",
        "episodes": [n1, n2],
        "rss_mb": rss,
        "growth": rss[1] / rss[0] - 1.0,
        "target": TARGETS["memory"],
        "statuses": statuses,
        "wall_s": time.perf_counter() - t0,
    }
