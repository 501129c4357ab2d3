"""Episodes in local worker processes: one simulator and one model per worker, kept.

Each worker is a process started with "spawn" (or "forkserver": MuJoCo's GL contexts and
torch's thread pools do not survive fork). It limits its CPU threads, calls
``sim.gl.configure()`` before anything imports mujoco, then runs :class:`EpisodeTask` s
through one :class:`~tools.evaluation.worker.EpisodeWorker` (scene environments and the
CLIP model stay loaded across episodes) and sends each record back; only the parent
writes results. Retries of dead workers are :class:`~.queue.TaskQueue`'s.

This module imports nothing heavy at import time: a spawned worker imports it first.
"""

from __future__ import annotations

import contextlib
import faulthandler
import multiprocessing as mp
import os
import signal
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection, wait
from multiprocessing.context import SpawnProcess
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clipnav.sim.errors import ClipNavError
from clipnav.tools.evaluation.backends.queue import (
    TaskQueue,
    WorkerInit,
    WorkerSetupError,
    describe_exit,
    make_worker,
    worker_init,
)
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, Record

if TYPE_CHECKING:  # it imports mujoco, which must wait for sim.gl.configure()
    from clipnav.navigator.spec import NavigatorSpec
    from clipnav.tools.evaluation.runner import ObserverFor

SHUTDOWN_TIMEOUT_S = 10.0


def _send_error(conn: Connection, exc: BaseException) -> None:
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    try:
        conn.send(("error", (exc, text)))
    except Exception:  # noqa: BLE001 - the exception itself may not pickle
        conn.send(("error", (None, text)))


def _worker_main(conn: Connection) -> None:
    """A worker process: receive the init, then tasks until None."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us on Ctrl-C
    faulthandler.enable()  # a crash prints its Python stack to stderr
    worker = None
    try:
        init: WorkerInit = conn.recv()
        worker = make_worker(init)
        conn.send(("ready", os.getpid()))
        while (task := conn.recv()) is not None:
            conn.send(("done", worker.run(task)))
    except EOFError:
        pass  # the parent went away
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which stops the run
        _send_error(conn, exc)
    finally:
        if worker is not None:
            worker.close()
        conn.close()


# ---------------------------------------------------------------- the parent
class _Proc:
    """One worker process as the parent sees it."""

    def __init__(self, ctx: Any, init: WorkerInit) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.process: SpawnProcess = ctx.Process(
            target=_worker_main, args=(child,), name="clipnav-worker", daemon=True
        )
        self.process.start()
        child.close()
        self.conn.send(init)
        self.ready = False
        self.task: EpisodeTask | None = None
        self.scene: Path | None = None

    def assign(self, task: EpisodeTask) -> None:
        self.task, self.scene = task, Path(task.scene_dir)
        self.conn.send(task)

    def messages(self) -> tuple[list[tuple[str, Any]], bool]:
        """Messages waiting on the pipe, and whether the pipe is still open."""
        out = []
        try:
            while self.conn.poll():
                out.append(self.conn.recv())
        except (EOFError, OSError):
            return out, False
        return out, True

    def stop(self) -> None:
        with contextlib.suppress(OSError):
            self.conn.send(None)


def _raise_worker_error(payload: tuple[BaseException | None, str]) -> None:
    exc, text = payload
    if isinstance(exc, ClipNavError):
        raise exc
    raise WorkerSetupError(f"a worker failed while setting up a scene:\n{text}")


def _shutdown(pool: list[_Proc]) -> None:
    for p in pool:
        p.stop()
    for p in pool:
        p.process.join(SHUTDOWN_TIMEOUT_S)
        if p.process.is_alive():
            p.process.terminate()
            p.process.join(SHUTDOWN_TIMEOUT_S)
        p.conn.close()


def run_local(
    tasks: list[EpisodeTask],
    spec: NavigatorSpec,
    parallel: ParallelConfig,
    on_record: Callable[[Record], None],
    *,
    observer_for: ObserverFor | None = None,
) -> None:
    """Run ``tasks`` on ``parallel.workers`` local processes; ``on_record`` gets each
    record (in the parent) as its episode finishes."""
    if not tasks:
        return
    init = worker_init(spec, parallel, observer_for)
    ctx = mp.get_context(parallel.start_method)
    queue = TaskQueue(list(tasks), parallel.max_attempts, spec.navigator)
    size = min(parallel.workers or 1, len(tasks))
    pool: list[_Proc] = []
    try:
        while queue.pending or any(p.task is not None for p in pool):
            busy = sum(p.task is not None for p in pool)
            while len(pool) < min(size, busy + queue.pending):
                pool.append(_Proc(ctx, init))
            for p in pool:
                if p.ready and p.task is None and queue.pending:
                    task = queue.take(p.scene)
                    if task is not None:
                        p.assign(task)
            ready = set(wait([p.conn for p in pool] + [p.process.sentinel for p in pool]))
            for p in list(pool):
                if p.conn not in ready and p.process.sentinel not in ready:
                    continue
                msgs, open_ = p.messages()
                for kind, payload in msgs:
                    if kind == "ready":
                        p.ready = True
                    elif kind == "done" and p.task is not None:
                        on_record(queue.finished(p.task, payload))
                        p.task = None
                    elif kind == "error":
                        _raise_worker_error(payload)
                if open_ and p.process.sentinel not in ready:
                    continue
                p.process.join(SHUTDOWN_TIMEOUT_S)
                pool.remove(p)
                p.conn.close()
                how = describe_exit(p.process.exitcode)
                if p.task is not None:
                    failed = queue.worker_died(p.task, how)
                    if failed is not None:
                        on_record(failed)
                        queue.check_hopeless()
                elif not p.ready:
                    raise WorkerSetupError(
                        f"a worker process exited ({how}) before it was ready; "
                        "its error output above says why"
                    )
    finally:
        _shutdown(pool)
