"""One writer per results directory: an ``fcntl`` lock on ``DIR/.lock`` held for a run.

The lock belongs to the process (the kernel drops it when the process ends, killed or
not), so a lock file left by a killed run is simply taken over. The file holds the
holder's pid, for the message a second run gets. The holder removes the file when it
lets go; taking the lock checks that the file locked is still the one at the path (a
run that let go and removed it in between is not mistaken for a free lock).
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from types import TracebackType

from clipnav.tools.results.records import ResultsError

LOCK_FILE = ".lock"


class RunLock:
    """``with RunLock(directory):`` makes ``directory`` if needed and holds its lock;
    ResultsError at once (naming the holder's pid) when another process holds it."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.path = self.directory / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultsError(f"cannot make {self.directory}: {exc.strerror or exc}") from None
        while self._fd is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise ResultsError(f"cannot write {self.path}: {exc.strerror or exc}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                raise ResultsError(
                    f"{self.directory} is being written by another clipnav run (pid {holder}); "
                    "wait for it to finish, or give another --out"
                ) from None
            if _same_file(fd, self.path):
                self._fd = fd
            else:  # the holder let go and removed the file after we opened it: retry
                os.close(fd)
        os.ftruncate(self._fd, 0)
        os.write(self._fd, f"{os.getpid()}\n".encode())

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


def _read_pid(fd: int) -> str:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        text = ""
    return text if text.isdigit() else "unknown"


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)
