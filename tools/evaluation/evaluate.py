"""`clipnav eval`: run a navigator over many episodes with resumable results.

Each finished episode is one fsync'ed line of ``RESULTS_DIR/episodes.jsonl``; re-running
the same command skips finished episodes; a different configuration in the same directory
is refused. An episode that raises is recorded as failed and the run goes on. At the end a
summary table, ``summary.json``/``summary.md``, and plots are written.

Episodes run in this process (the default), in local worker processes
(``ParallelConfig(workers=N)``, :mod:`tools.evaluation.backends.local`) or on a Ray
cluster (``ParallelConfig(ray_address=...)``, :mod:`tools.evaluation.backends.ray`).
Every backend runs :class:`EpisodeTask` s through the same :class:`EpisodeWorker`, and
only this process writes the results file, so a parallel run records what a serial one
does (in the order episodes finish rather than the order they were listed).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from clipnav.navigator.scorers import capability
from clipnav.navigator.scorers.capability import PrecisionChoice, ThreadChoice
from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.scene import load_meta, scene_fingerprint
from clipnav.tools.episodes.benchmark_set import benchmark_scenes
from clipnav.tools.episodes.episode import (
    EpisodeError,
    SceneJob,
    check_in_scene,
    load_episodes,
    select_episodes,
)
from clipnav.tools.evaluation.backends.local import run_local
from clipnav.tools.evaluation.backends.ray import run_ray
from clipnav.tools.evaluation.preflight import Unnavigable, preflight, scene_directory
from clipnav.tools.evaluation.runner import ObserverFor, RunnerConfig
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, Record, pending_tasks
from clipnav.tools.evaluation.worker import EpisodeWorker
from clipnav.tools.results.lock import RunLock
from clipnav.tools.results.metrics import METRIC_CONVENTIONS
from clipnav.tools.results.resume import changed_keys, check_unchanged
from clipnav.tools.results.store import (
    EPISODES_FILE,
    ResultsStore,
    check_same_config,
    read_records,
)
from tqdm import tqdm


def jobs_from_scenes(
    scene_dirs: Sequence[Path],
    selector: str | None = None,
    episodes_file: Path | None = None,
    *,
    episodes_files: Sequence[Path] | None = None,
) -> list[SceneJob]:
    """Episodes from each scene's ``episodes.json`` (or one given file, or one file per
    scene), filtered, each checked against its scene (the scene's name, its objects and
    rooms). EpisodeError for a scene given twice, two scenes of one name, or a scene with
    no episode to run."""
    dirs = [scene_directory(Path(d)) for d in scene_dirs]
    seen: dict[Path, Path] = {}
    for d in dirs:
        if d.resolve() in seen:
            raise EpisodeError(
                f"the scene {seen[d.resolve()]} is given twice (as {d}); give it once"
            )
        seen[d.resolve()] = d
    jobs: list[SceneJob] = []
    names: dict[str, Path] = {}
    for i, d in enumerate(dirs):
        if episodes_files is not None:
            path = Path(episodes_files[i])
        else:
            path = Path(episodes_file) if episodes_file else d / "episodes.json"
        meta = load_meta(d)
        if meta.name in names:
            raise EpisodeError(
                f"scenes {names[meta.name]} and {d} are both named {meta.name!r} in their "
                "scene.json; results are keyed by scene name, so run scenes of distinct names"
            )
        names[meta.name] = d
        episodes = load_episodes(path)
        check_in_scene(episodes, meta, path)
        chosen = select_episodes(episodes, selector, path)
        if not chosen:
            raise EpisodeError(f"{path} holds no episodes: nothing to run for the scene {d}")
        jobs.append(SceneJob(d, tuple(chosen), path))  # fingerprinted after preflight
    return jobs


def jobs_from_benchmark(benchmark: Path, selector: str | None = None) -> list[SceneJob]:
    scenes = benchmark_scenes(benchmark)
    return jobs_from_scenes(
        [s.directory for s in scenes], selector, episodes_files=[s.episodes for s in scenes]
    )


def machine_record(
    spec: NavigatorSpec, precision: PrecisionChoice | None, parallel: ParallelConfig
) -> dict[str, Any]:
    """This machine's CPU, and the CLIP precision and threads chosen on it and why."""
    cpu = capability.probe_cpu()
    out: dict[str, Any] = {"cpu": cpu.model, "cpu_flags": list(cpu.flags), "bf16": cpu.bf16_note}
    if precision is not None:
        out["clip_precision"] = precision.precision
        out["clip_precision_reason"] = precision.reason
    if spec.uses_clip:
        if parallel.backend == "serial":
            threads = capability.thread_count(spec.clip_threads)
        else:
            threads = ThreadChoice(parallel.threads(spec.requirements.threads), "per worker")
        out["clip_threads"], out["clip_threads_reason"] = threads.threads, threads.reason
    return out


def run_config(
    spec: NavigatorSpec,
    seed: int,
    jobs: Sequence[SceneJob],
    parallel: ParallelConfig = ParallelConfig(),
    precision: PrecisionChoice | None = None,
) -> dict[str, Any]:
    """What identifies a run: navigator settings, seed and how metrics are computed
    (episode choice may grow). ``workers`` and ``machine`` (what the CPU is, and why
    ``precision`` was chosen: give the choice of the spec before it was resolved) are
    recorded but ignored by the fingerprint (they do not change results)."""
    serial = parallel.backend == "serial"
    return {
        "machine": machine_record(spec, precision or spec.precision_choice(), parallel),
        "navigator": {"name": spec.navigator, **spec.to_json()},
        "seed": seed,
        "runner": dict(RunnerConfig().__dict__),
        "metrics": dict(METRIC_CONVENTIONS),
        "workers": {
            "backend": parallel.backend,
            "count": parallel.workers,
            "threads": spec.clip_threads if serial else parallel.threads(spec.requirements.threads),
        },
    }


class _Recorder:
    """The parent's side of every backend: stamp each record with its scene's
    fingerprint, append it, advance the progress bar."""

    def __init__(
        self,
        store: ResultsStore,
        bar: tqdm,  # type: ignore[type-arg]
        fingerprints: dict[str, str],
    ) -> None:
        self.store, self.bar, self.fingerprints = store, bar, fingerprints
        self.ok = self.failed = 0

    def stamped(self, record: Record) -> Record:
        return record.with_scene_fingerprint(self.fingerprints[record.scene])

    def __call__(self, record: Record) -> None:
        self.store.append(self.stamped(record))
        if record.status == "ok":
            self.ok += 1
        else:
            self.failed += 1
        self.bar.update(1)
        self.bar.set_postfix_str(f"{record.scene} ok={self.ok} errors={self.failed}")


def evaluate(
    jobs: Sequence[SceneJob],
    spec: NavigatorSpec,
    out: Path,
    *,
    seed: int = 0,
    progress: bool = True,
    observer_for: ObserverFor | None = None,
    factory: NavigatorFactory | None = None,
    parallel: ParallelConfig = ParallelConfig(),
    retry_failed: bool = False,
    rerun_changed: bool = False,
    unnavigable: Unnavigable = "refuse",
    log: Callable[[str], None] | None = None,
    after: Callable[[ResultsStore], None] | None = None,
) -> ResultsStore:
    """Run every not-yet-finished episode of ``jobs``; returns the results store.

    Every input is checked first (:func:`~tools.evaluation.preflight.preflight`); nothing
    is written before it passes. The results directory is then locked for the run
    (:class:`~tools.results.lock.RunLock`: a second run on it stops at once), and a
    resumed run refuses records whose episode or scene changed unless ``rerun_changed``
    (:mod:`tools.results.resume`). ``factory`` (a preloaded model) is used by the serial
    backend only; workers build their own. ``observer_for`` must pickle for the parallel
    backends. ``retry_failed`` runs episodes recorded as failed again; ``unnavigable``:
    "refuse" episodes that start or end off the navigable map, or "fail" (record them as
    failed). ``log`` hears how many episodes a resumed run skips and runs; ``after`` is
    called with the store before the lock is let go (the summary).
    """
    backend = parallel.backend
    if factory is not None and backend != "serial":
        raise ConfigError(
            f"a prebuilt factory cannot be shared with {backend} workers; "
            "leave factory=None (each worker loads the model once)"
        )
    precision = spec.precision_choice()  # why auto chose it, before it is resolved
    spec = spec.resolved()  # workers run, and run.json records, this machine's precision
    if backend == "serial":
        factory = factory or NavigatorFactory(spec)
    offmap = preflight(
        jobs, spec, out, seed=seed, parallel=parallel, factory=factory, unnavigable=unnavigable
    )
    jobs = [j if j.scene_fingerprint else replace(j, scene_fingerprint=scene_fingerprint(
        j.scene_dir)) for j in jobs]  # fmt: skip
    config = run_config(spec, seed, jobs, parallel, precision)
    out = Path(out)
    created = not os.path.lexists(out)
    with RunLock(out):
        try:
            rerun = _changed(out, config, jobs, rerun_changed, retry_failed)
            store = ResultsStore(out, config, retry_failed=retry_failed, rerun=rerun)
            _run(store, jobs, spec, seed, offmap, progress, observer_for, factory, parallel, log)
            if after is not None:
                after(store)
        except (ClipNavError, OSError):
            if created:
                _discard_unused(out)
            raise
    return store


def _discard_unused(out: Path) -> None:
    """Remove the results directory this run made when it holds no record (a write that
    failed before the first episode was recorded: nothing in it to resume). The caller
    holds its lock, so every file in it is this run's."""
    records = out / EPISODES_FILE
    if not (records.is_file() and records.stat().st_size > 0):
        shutil.rmtree(out, ignore_errors=True)


def _changed(
    out: Path,
    config: dict[str, Any],
    jobs: Sequence[SceneJob],
    rerun_changed: bool,
    retry_failed: bool,
) -> set[tuple[str, str]]:
    """Keys of recorded episodes to run again (changed since recorded, with
    ``rerun_changed``); ResultsError when some changed and it is not set (failed ones
    aside when ``retry_failed``: they run again anyway). Read-only."""
    if not (out / "run.json").exists():
        return set()
    check_same_config(out, config)
    records = read_records(out)
    changed = changed_keys(records, jobs)
    if retry_failed:  # failed records run again anyway: not stale results
        failed = {(r["scene"], r["episode_id"]) for r in records if r["status"] == "failed"}
        changed = [c for c in changed if c.key not in failed]
    if not rerun_changed:
        check_unchanged(out, changed)
    return {c.key for c in changed}


def _run(
    store: ResultsStore,
    jobs: Sequence[SceneJob],
    spec: NavigatorSpec,
    seed: int,
    offmap: list[Record],
    progress: bool,
    observer_for: ObserverFor | None,
    factory: NavigatorFactory | None,
    parallel: ParallelConfig,
    log: Callable[[str], None] | None,
) -> None:
    skip = store.done_ids()
    if log is not None:
        _report_resume(store, jobs, skip, log)
    bar = tqdm(total=0, disable=not progress, unit="ep", desc=f"eval {spec.navigator}")
    record = _Recorder(store, bar, {j.episodes[0].scene: j.scene_fingerprint for j in jobs})
    for r in offmap:
        if r.key not in skip:
            store.append(record.stamped(r))
    tasks = pending_tasks(jobs, seed, skip | {r.key for r in offmap})
    bar.reset(total=len(tasks))
    try:
        _run_tasks(tasks, spec, parallel, record, factory, observer_for)
    finally:
        bar.close()


def _run_tasks(
    tasks: list[EpisodeTask],
    spec: NavigatorSpec,
    parallel: ParallelConfig,
    record: Callable[[Record], None],
    factory: NavigatorFactory | None,
    observer_for: ObserverFor | None,
) -> None:
    """Run ``tasks`` on ``parallel``'s backend, handing each record to ``record``;
    the serial backend runs them here, with ``factory``."""
    if parallel.backend == "local":
        run_local(tasks, spec, parallel, record, observer_for=observer_for)
        return
    if parallel.backend == "ray":
        run_ray(tasks, spec, parallel, record, observer_for=observer_for)
        return
    worker = EpisodeWorker(
        factory or NavigatorFactory(spec), observer_for, max_open_scenes=parallel.max_open_scenes
    )
    try:
        for task in tasks:
            record(worker.run(task))
    finally:
        worker.close()


def _report_resume(
    store: ResultsStore,
    jobs: Sequence[SceneJob],
    skip: set[tuple[str, str]],
    log: Callable[[str], None],
) -> None:
    """One line when ``store`` already holds some of ``jobs``' episodes."""
    latest = {(r["scene"], r["episode_id"]): r["status"] for r in store.records()}
    keys = [(e.scene, e.id) for j in jobs for e in j.episodes]
    recorded = [latest[k] for k in keys if k in latest]
    if not recorded:
        return
    ok, failed = recorded.count("ok"), recorded.count("failed")
    skipped = sum(k in skip for k in keys)
    errors = f"{failed} error" + ("" if failed == 1 else "s")
    retry = "; the errors run again" if store.retry_failed and failed else ""
    changed = sum(k in store.rerun for k in keys)
    rerun = f", {changed} changed run again" if changed else ""
    log(
        f"resuming {store.directory}: {len(recorded)} of {len(keys)} episodes already recorded "
        f"({ok} ok, {errors}{retry}{rerun}); skipping {skipped}, running "
        f"{len(keys) - skipped}"
    )
    if skipped == len(keys):
        log(f"every episode of this run is recorded in {store.directory}: nothing to run")
