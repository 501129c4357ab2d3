"""Episodes on a Ray cluster: one actor per worker. The only module that imports ``ray``.

Ray is an optional extra (``pip install 'clipnav[ray]'``). Each actor is a worker of
:mod:`tools.evaluation.backends.local` (threads limited, GL configured, one simulator per
scene and one model, kept across episodes) and returns records to this process, which
writes them. An actor that dies has its episode retried on a fresh actor, as local
workers do.

Every node must have clipnav installed and see the scene directories at the same paths
(a shared filesystem). ``ray_address="local"`` starts a private local cluster.
"""

from __future__ import annotations

import os
import pickle
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.tools.evaluation.backends.queue import (
    TaskQueue,
    WorkerSetupError,
    limit_threads,
    make_worker,
    worker_init,
)
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, Record

if TYPE_CHECKING:  # it imports mujoco, which must wait for sim.gl.configure()
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.evaluation.runner import ObserverFor

INSTALL_HINT = "Ray is an optional extra of clipnav: pip install 'clipnav[ray]'"
LOCAL_OBJECT_STORE_BYTES = 256 * 1024 * 1024
"""Object store of a private local cluster: records are small."""


def import_ray() -> Any:
    """The ``ray`` module, or a ConfigError that names the extra to install."""
    try:
        import ray
    except ImportError as exc:
        raise ConfigError(f"running on Ray needs the ray package ({exc}). {INSTALL_HINT}") from exc
    return ray


class EpisodeActor:
    """A Ray actor around one EpisodeWorker (the class is wrapped by ``ray.remote`` at run).

    It gets its :class:`WorkerInit` pickled: the navigator spec in it imports mujoco when
    it is unpickled, which must wait until threads are limited and GL is chosen here (the
    workers of a cluster started with ``ray start`` do not inherit this process's
    ``MUJOCO_GL``, nor the GL library a node has)."""

    def __init__(self, threads: int, init: bytes) -> None:
        limit_threads(threads)
        from clipnav.sim import gl

        gl.configure()
        self.worker = make_worker(pickle.loads(init))  # bytes this run pickled

    def pid(self) -> int:
        return os.getpid()

    def run(self, task: EpisodeTask) -> Record:
        return self.worker.run(task)


def describe_actor_death(exc: BaseException) -> str:
    """A one-line account of a dead actor, with the exit code or detail Ray gives."""
    text = str(exc)
    pid = re.search(r"\bpid: (\d+)", text)
    kind = re.search(r"exit type: (\w+)", text, re.I)
    detail = re.search(r"exit detail: ([^.\n]*)", text, re.I)
    parts = [f"pid {pid.group(1)}"] if pid else []
    if kind:
        parts.append(f"exit type {kind.group(1)}")
    if detail:
        parts.append(detail.group(1).strip())
    if not parts:
        parts.append(text.strip().splitlines()[0][:200] if text.strip() else type(exc).__name__)
    return f"Ray actor process died ({'; '.join(parts)}; Ray does not pass on its exit code)"


@dataclass
class _Slot:
    """One actor: ``ready`` once its first call (``pid``) returned, so that an actor Ray
    cannot place (its node died, no CPU is free) never holds an episode."""

    actor: Any
    scene: Path | None = None
    task: EpisodeTask | None = None
    ready: bool = False


def _connect(ray: Any, address: str) -> bool:
    """Connect to (or, for "local", start) a cluster; True if this call started it."""
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "warning"}
    if address == "local":
        kwargs["object_store_memory"] = LOCAL_OBJECT_STORE_BYTES
    try:
        ray.init(address=address, **kwargs)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise ConfigError(
            f"could not connect to the Ray cluster at {address!r}: {exc}. Give the address "
            "of a running cluster ('auto', HOST:PORT, ray://HOST:10001) or 'local'"
        ) from exc
    return True


def _raise_setup_error(exc: BaseException) -> None:
    cause = getattr(exc, "cause", None)
    if isinstance(cause, ClipNavError):
        raise cause
    raise WorkerSetupError(f"a Ray worker failed while setting up a scene: {exc}") from exc


def run_ray(
    tasks: list[EpisodeTask],
    spec: NavigatorSpec,
    parallel: ParallelConfig,
    on_record: Callable[[Record], None],
    *,
    observer_for: ObserverFor | None = None,
) -> None:
    """Run ``tasks`` on Ray actors at ``parallel.ray_address``; ``on_record`` gets each
    record here as its episode finishes. An actor gets episodes once it is up; one that
    dies (or whose node dies) has its episode retried on another. Actors are killed at the
    end; a cluster this call started is shut down."""
    if not tasks:
        return
    ray = import_ray()
    init = worker_init(spec, parallel, observer_for)
    address = parallel.ray_address or "auto"
    started = _connect(ray, address)
    options: dict[str, Any] = {"num_cpus": init.threads, "max_restarts": 0, "max_task_retries": 0}
    actor_cls = ray.remote(EpisodeActor).options(**options)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = min(parallel.workers or max(1, cpus // init.threads), len(tasks))
    queue = TaskQueue(list(tasks), parallel.max_attempts, spec.navigator)
    payload = pickle.dumps(init)
    slots: list[_Slot] = []
    waiting: dict[Any, _Slot] = {}  # object ref -> its actor: a first call or an episode
    try:
        while queue.pending or any(s.task is not None for s in slots):
            busy = sum(s.task is not None for s in slots)
            while len(slots) < min(size, busy + queue.pending):
                slot = _Slot(actor_cls.remote(init.threads, payload))
                slots.append(slot)
                waiting[slot.actor.pid.remote()] = slot
            for slot in slots:
                if slot.ready and slot.task is None and queue.pending:
                    task = queue.take(slot.scene)
                    if task is not None:
                        slot.task, slot.scene = task, Path(task.scene_dir)
                        waiting[slot.actor.run.remote(task)] = slot
            [ref], _ = ray.wait(list(waiting), num_returns=1)
            _collect(ray, ref, waiting.pop(ref), slots, queue, on_record)
    finally:
        for slot in slots:
            ray.kill(slot.actor, no_restart=True)
        if started:
            ray.shutdown()


def _collect(
    ray: Any,
    ref: Any,
    slot: _Slot,
    slots: list[_Slot],
    queue: TaskQueue,
    on_record: Callable[[Record], None],
) -> None:
    """The outcome of one finished call of ``slot``'s actor: it is up (its first call), an
    episode's record, or the actor's death (its episode, if any, retried or failed)."""
    task, slot.task = slot.task, None
    try:
        value = ray.get(ref)
    except ray.exceptions.RayActorError as exc:
        if getattr(exc, "actor_init_failed", False):
            _raise_setup_error(exc)
        slots.remove(slot)
        ray.kill(slot.actor, no_restart=True)
        if task is None:
            return  # died before its first episode
        failed = queue.worker_died(task, describe_actor_death(exc))
        if failed is not None:
            on_record(failed)
            queue.check_hopeless()
    except ray.exceptions.RayTaskError as exc:
        _raise_setup_error(exc)
    else:
        if task is None:
            slot.ready = True
        else:
            on_record(queue.finished(task, value))
