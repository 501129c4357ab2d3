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

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from clipnav.navigator.spec import NavigatorFactory, NavigatorSpec
from clipnav.sim.errors import ConfigError
from clipnav.tools.episodes.benchmark_set import load_benchmark
from clipnav.tools.episodes.episode import SceneJob, load_episodes, select_episodes
from clipnav.tools.evaluation.backends.local import run_local
from clipnav.tools.evaluation.backends.ray import run_ray
from clipnav.tools.evaluation.preflight import Unnavigable, preflight, scene_directory
from clipnav.tools.evaluation.runner import ObserverFor, RunnerConfig
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, Record, pending_tasks
from clipnav.tools.evaluation.worker import EpisodeWorker
from clipnav.tools.results.metrics import METRIC_CONVENTIONS
from clipnav.tools.results.store import ResultsStore
from tqdm import tqdm


def jobs_from_scenes(
    scene_dirs: Sequence[Path], selector: str | None = None, episodes_file: Path | None = None
) -> list[SceneJob]:
    """Episodes from each scene's ``episodes.json`` (or one given file), filtered."""
    jobs = []
    for d in scene_dirs:
        d = scene_directory(Path(d))
        path = Path(episodes_file) if episodes_file else d / "episodes.json"
        eps = select_episodes(load_episodes(path), selector)
        jobs.append(SceneJob(d, tuple(eps)))
    return jobs


def jobs_from_benchmark(benchmark: Path, selector: str | None = None) -> list[SceneJob]:
    return jobs_from_scenes(load_benchmark(benchmark), selector)


def run_config(
    spec: NavigatorSpec,
    seed: int,
    jobs: Sequence[SceneJob],
    parallel: ParallelConfig = ParallelConfig(),
) -> dict[str, Any]:
    """What identifies a run: navigator settings, seed and how metrics are computed
    (episode choice may grow). ``workers`` is recorded but ignored by the fingerprint
    (it does not change results)."""
    serial = parallel.backend == "serial"
    return {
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
    """The parent's side of every backend: append each record, advance the progress bar."""

    def __init__(self, store: ResultsStore, bar: tqdm) -> None:  # type: ignore[type-arg]
        self.store, self.bar = store, bar
        self.ok = self.failed = 0

    def __call__(self, record: Record) -> None:
        self.store.append(record)
        if record["status"] == "ok":
            self.ok += 1
        else:
            self.failed += 1
        self.bar.update(1)
        self.bar.set_postfix_str(f"{record['scene']} ok={self.ok} errors={self.failed}")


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
    unnavigable: Unnavigable = "refuse",
    log: Callable[[str], None] | None = None,
) -> ResultsStore:
    """Run every not-yet-finished episode of ``jobs``; returns the results store.

    Every input is checked first (:func:`~tools.evaluation.preflight.preflight`); nothing
    is written before it passes. ``factory`` (a preloaded model) is used by the serial
    backend only; workers build their own. ``observer_for`` must pickle for the parallel
    backends. ``retry_failed`` runs episodes recorded as failed again; ``unnavigable``:
    "refuse" episodes that start or end off the navigable map, or "fail" (record them as
    failed). ``log`` hears how many episodes a resumed run skips and runs.
    """
    backend = parallel.backend
    if factory is not None and backend != "serial":
        raise ConfigError(
            f"a prebuilt factory cannot be shared with {backend} workers; "
            "leave factory=None (each worker loads the model once)"
        )
    spec = spec.resolved()  # workers run, and run.json records, this machine's precision
    if backend == "serial":
        factory = factory or NavigatorFactory(spec)
    offmap = preflight(
        jobs, spec, out, seed=seed, parallel=parallel, factory=factory, unnavigable=unnavigable
    )
    store = ResultsStore(
        Path(out), run_config(spec, seed, jobs, parallel), retry_failed=retry_failed
    )
    skip = store.done_ids()
    if log is not None:
        _report_resume(store, jobs, skip, log)
    for r in offmap:
        key = (r["scene"], r["episode_id"])
        if key not in skip:
            store.append(r)
    tasks = pending_tasks(jobs, seed, skip | {(r["scene"], r["episode_id"]) for r in offmap})
    bar = tqdm(total=len(tasks), disable=not progress, unit="ep", desc=f"eval {spec.navigator}")
    try:
        _run_tasks(tasks, spec, parallel, _Recorder(store, bar), factory, observer_for)
    finally:
        bar.close()
    return store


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
    log(
        f"resuming {store.directory}: {len(recorded)} of {len(keys)} episodes already recorded "
        f"({ok} ok, {errors}{retry}); skipping {skipped}, running {len(keys) - skipped}"
    )
