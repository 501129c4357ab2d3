"""One writer per results directory: an ``fcntl`` lock on ``DIR/.lock`` held for a run.

The lock belongs to the process (the kernel drops it when the process ends, killed or
not), so a lock file left by a killed run is simply taken over. The file holds the
holder's pid, for the message a second run gets. The holder removes the file when it
lets go; taking the lock checks that the file locked is still the one at the path (a
run that let go and removed it in between is not mistaken for a free lock).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from pathlib import Path
from types import TracebackType

from clipnav.tools.results.durable import write_error
from clipnav.tools.results.records import ResultsError

LOCK_FILE = ".lock"
PID_WAIT = 1.0
"""Seconds a second run waits for the holder's pid to appear in the lock file."""


class RunLock:
    """``with RunLock(directory):`` makes ``directory`` if needed and holds its lock;
    ResultsError at once (naming the holder's pid) when another process holds it."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.path = self.directory / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        created = not os.path.lexists(self.directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultsError(f"cannot make {self.directory}: {exc.strerror or exc}") from None
        try:
            self._take()
        except ResultsError:
            if created:  # made here, and left empty: another holder has its lock file in it
                _rmdir_if_empty(self.directory)
            raise

    def _take(self) -> None:
        while self._fd is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise write_error(self.path, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder_pid(fd)
                os.close(fd)
                raise ResultsError(
                    f"{self.directory} is being written by another clipnav run (pid {holder}); "
                    "wait for it to finish, or give another --out"
                ) from None
            if _same_file(fd, self.path):
                self._fd = fd
            else:  # the holder let go and removed the file after we opened it: retry
                os.close(fd)
        try:
            os.ftruncate(self._fd, 0)
            os.write(self._fd, f"{os.getpid()}\n".encode())
        except OSError as exc:
            self.release()
            raise write_error(self.path, exc) from None

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        finally:
            os.close(self._fd)  # drops the lock
            self._fd = None

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def _holder_pid(fd: int) -> str:
    """The pid the holder wrote; a holder that has the lock but has not written its pid yet
    is waited for (at most :data:`PID_WAIT` seconds), so the message can name it."""
    deadline = time.monotonic() + PID_WAIT
    while True:
        try:
            text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        except OSError:
            text = ""
        if text.isdigit() or time.monotonic() > deadline:
            return text if text.isdigit() else "unknown"
        time.sleep(0.01)


def _rmdir_if_empty(directory: Path) -> None:
    with contextlib.suppress(OSError):  # not empty (another run's files), or gone: leave it
        directory.rmdir()


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)
