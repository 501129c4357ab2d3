"""What an evaluation runs, as plain values every backend shares: episode tasks and
their seeds, and where episodes run (scene jobs are ``tools.episodes.episode.SceneJob``).
Imports no simulator (no mujoco): a spawned worker process imports it before choosing the
GL backend."""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from clipnav.sim.errors import ConfigError
from clipnav.tools.episodes.episode import Episode, SceneJob
from clipnav.tools.results.records import EpisodeRecord

START_METHODS = ("spawn", "forkserver")
Record = EpisodeRecord
"""One line of a results file (:mod:`tools.results.records` has the keys)."""


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run: its scene directory, the episode, its seed; ``attempt`` counts
    from 1 (a retry after a worker died is attempt 2)."""

    scene_dir: Path
    episode: Episode
    seed: int
    attempt: int = 1

    @property
    def key(self) -> tuple[str, str]:
        return (self.episode.scene, self.episode.id)

    def failed(self, navigator: str, error: BaseException) -> Record:
        """The ``status: "failed"`` record of this task, carrying ``error``."""
        return episode_failed(self.episode, navigator, self.seed, error)


def episode_failed(episode: Episode, navigator: str, seed: int, error: BaseException) -> Record:
    """The ``status: "failed"`` record of ``episode`` run with ``seed``, carrying ``error``."""
    return EpisodeRecord.failed(episode, navigator=navigator, seed=seed, error=error)


@dataclass(frozen=True)
class ParallelConfig:
    """Where episodes run. Speed only: results do not depend on it.

    workers: None: 1 without Ray (the serial loop in this process), the cluster's CPUs /
    threads with Ray. ray_address: "local" starts a private local cluster; None: no Ray.
    threads_per_worker: torch CPU threads per worker; None: the spec's threads.
    start_method: multiprocessing start method (MuJoCo GL contexts and torch do not survive
    fork). max_attempts: runs of an episode whose worker died, each on a fresh worker,
    before it is recorded as failed. max_open_scenes: environments a worker keeps open.
    """

    workers: int | None = None
    """episodes in parallel: local worker processes (default 1: this process), or Ray actors with --ray (default: the cluster's CPUs); --clip-threads sets each worker's torch threads (default 1)"""  # noqa: E501
    ray_address: str | None = None
    """run on a Ray cluster: auto, HOST:PORT, ray://HOST:10001, or local (a private local cluster); needs pip install 'clipnav[ray]'"""  # noqa: E501
    threads_per_worker: int | None = None
    start_method: str = "spawn"
    max_attempts: int = 2
    max_open_scenes: int = 2

    def __post_init__(self) -> None:
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise ConfigError(f"workers must be None or an int >= 1, got {self.workers!r}")
        t = self.threads_per_worker
        if t is not None and (not isinstance(t, int) or t < 1):
            raise ConfigError(f"threads_per_worker must be None or an int >= 1, got {t!r}")
        if self.start_method not in START_METHODS:
            raise ConfigError(
                f"start_method must be one of {START_METHODS}, got {self.start_method!r}"
            )
        if self.max_attempts < 1 or self.max_open_scenes < 1:
            raise ConfigError("max_attempts and max_open_scenes must be >= 1")
        if self.ray_address is not None and not self.ray_address.strip():
            raise ConfigError("ray_address must be a non-empty address, or None for no Ray")

    @property
    def backend(self) -> str:
        """ "ray", "local" (worker processes) or "serial" (this process)."""
        if self.ray_address is not None:
            return "ray"
        return "local" if (self.workers or 1) > 1 else "serial"

    def threads(self, spec_threads: int) -> int:
        """Torch threads per worker: ``threads_per_worker``, else the spec's."""
        return self.threads_per_worker or spec_threads


def episode_seed(seed: int, scene: str, episode_id: str) -> int:
    """A per-episode seed independent of run order (so parallel == serial)."""
    return zlib.crc32(f"{seed}:{scene}:{episode_id}".encode()) & 0x7FFFFFFF


def pending_tasks(
    jobs: Sequence[SceneJob], seed: int, done: set[tuple[str, str]]
) -> list[EpisodeTask]:
    """Tasks for every episode of ``jobs`` not in ``done``, in job order."""
    return [
        EpisodeTask(j.scene_dir, e, episode_seed(seed, e.scene, e.id))
        for j in jobs
        for e in j.episodes
        if (e.scene, e.id) not in done
    ]
