"""What every parallel backend shares: the pending-task queue with retries of episodes
whose worker died, and how a worker is built from its pickled :class:`WorkerInit`.

A worker that dies (killed, segfault) has its episode run again on a fresh worker, up to
``ParallelConfig.max_attempts`` runs in all; then the episode is recorded as failed with
the exit codes, and the run goes on.

This module imports nothing heavy at import time (no mujoco, no torch): a spawned worker
imports it first, then limits its threads and chooses the GL backend in
:func:`make_worker` before the simulator is imported.
"""

from __future__ import annotations

import os
import pickle
import signal
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, Record

if TYPE_CHECKING:  # both import mujoco, which must wait for sim.gl.configure()
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.evaluation.runner import ObserverFor
    from clipnav.tools.evaluation.worker import EpisodeWorker

THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
HOPELESS_AFTER = 3
"""Episodes failed by worker deaths, with none finished, after which the run stops."""


class WorkerDiedError(ClipNavError):
    """A worker process died (killed, crashed) while running an episode, on every attempt."""


class WorkerSetupError(ClipNavError):
    """A worker could not start, or could not open a scene or build its navigator."""


@dataclass(frozen=True)
class WorkerInit:
    """What a worker is built from (pickled to it once). threads: torch CPU threads."""

    spec: NavigatorSpec
    observer_for: ObserverFor | None
    threads: int
    max_open_scenes: int


def worker_init(
    spec: NavigatorSpec, parallel: ParallelConfig, observer_for: ObserverFor | None
) -> WorkerInit:
    """The init of every worker of a run; raises ConfigError if it cannot be pickled."""
    init = WorkerInit(
        spec, observer_for, parallel.threads(spec.requirements.threads), parallel.max_open_scenes
    )
    try:
        pickle.dumps(init)
    except Exception as exc:  # noqa: BLE001 - pickling raises many types
        raise ConfigError(
            f"observer_for must pickle to run with workers ({exc}); use a module-level "
            "callable object such as tools.viz.recording.ObserverFactory"
        ) from exc
    return init


def describe_exit(exitcode: int | None) -> str:
    """``"exit code 3"``, ``"killed by signal SIGKILL (exit code -9)"``."""
    if exitcode is None:
        return "exit code unknown"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"killed by signal {name} (exit code {exitcode})"
    return f"exit code {exitcode}"


@dataclass
class TaskQueue:
    """Pending tasks: a worker's own scene first (its environment is open), retries
    before anything else; worker deaths counted per episode."""

    tasks: list[EpisodeTask]
    max_attempts: int
    navigator: str
    _by_scene: dict[Path, deque[EpisodeTask]] = field(init=False)
    _retries: deque[EpisodeTask] = field(init=False, default_factory=deque)
    _deaths: dict[tuple[str, str], list[str]] = field(init=False, default_factory=dict)
    _finished: int = field(init=False, default=0)
    _exhausted: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self._by_scene = {}
        for t in self.tasks:
            self._by_scene.setdefault(Path(t.scene_dir), deque()).append(t)

    @property
    def pending(self) -> int:
        return len(self._retries) + sum(len(q) for q in self._by_scene.values())

    def take(self, scene: Path | None = None) -> EpisodeTask | None:
        """The next task, preferring ``scene``; None when nothing is pending."""
        if self._retries:
            return self._retries.popleft()
        if scene is not None and self._by_scene.get(Path(scene)):
            return self._by_scene[Path(scene)].popleft()
        for q in self._by_scene.values():
            if q:
                return q.popleft()
        return None

    def deaths(self, task: EpisodeTask) -> list[str]:
        """How earlier attempts of ``task``'s episode ended (empty: none died)."""
        return list(self._deaths.get(task.key, []))

    def worker_died(self, task: EpisodeTask, how: str) -> Record | None:
        """Requeue ``task`` as a retry (None) or, attempts used up, its failed record."""
        deaths = self._deaths.setdefault(task.key, [])
        deaths.append(how)
        if task.attempt < self.max_attempts:
            self._retries.append(replace(task, attempt=task.attempt + 1))
            return None
        self._exhausted += 1
        error = WorkerDiedError(
            f"the worker process died while running this episode, on each of "
            f"{len(deaths)} attempts ({'; '.join(deaths)}); each retry ran on a fresh worker"
        )
        return task.failed(self.navigator, error)

    def finished(self, task: EpisodeTask, record: Record) -> Record:
        """Count a record a worker sent back; add ``worker_deaths`` if attempts died."""
        self._finished += 1
        deaths = self.deaths(task)
        if not deaths:
            return record
        return replace(record, extra={**record.extra, "worker_deaths": deaths})

    def check_hopeless(self) -> None:
        """Raise when workers die on every episode (a systematic crash, not one episode)."""
        if self._finished == 0 and self._exhausted >= HOPELESS_AFTER:
            last = next(reversed(self._deaths.values()))[-1]
            raise WorkerDiedError(
                f"worker processes died on every attempt of the first {self._exhausted} "
                f"episodes and finished none (last: {last}); stopping, as this looks "
                "systematic. `clipnav run --scene DIR --episode ID` with the same navigator and "
                "scorer flags shows the crash in the foreground"
            )


# ---------------------------------------------------------------- inside a worker
def limit_threads(threads: int) -> None:
    """CPU thread limits for libraries not imported yet (torch reads them at import)."""
    for name in THREAD_ENV:
        os.environ[name] = str(threads)


def make_worker(init: WorkerInit) -> EpisodeWorker:
    """A worker's EpisodeWorker: threads limited and GL chosen before mujoco is imported
    (hence the imports inside)."""
    limit_threads(init.threads)
    from clipnav.sim import gl

    gl.configure()
    from clipnav.navigator.spec import NavigatorFactory
    from clipnav.tools.evaluation.worker import EpisodeWorker

    spec = init.spec
    if spec.uses_clip:
        spec = replace(spec, clip_threads=init.threads)  # speed only: not in to_json()
    return EpisodeWorker(
        NavigatorFactory(spec), init.observer_for, max_open_scenes=init.max_open_scenes
    )
