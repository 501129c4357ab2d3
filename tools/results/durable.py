"""Durable writes of a results directory: a JSON file replaced whole, and a line appended
and fsync'ed, each undone when the OS refuses it part-way (a full disk, a file system
turned read-only), so a failed write leaves the file as it was. OS errors become one
:class:`~tools.results.records.ResultsError` line naming the file."""

from __future__ import annotations

import contextlib
import errno
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

from clipnav.tools.results.records import ResultsError


def write_error(path: Path, exc: OSError) -> ResultsError:
    """``cannot write PATH: No space left on device (ENOSPC)``."""
    name = errno.errorcode.get(exc.errno or 0, "")
    return ResultsError(
        f"cannot write {path}: {exc.strerror or exc}" + (f" ({name})" if name else "")
    )


def write_json_atomic(path: Path, value: Any, default: Callable[[Any], Any]) -> None:
    """``value`` as indented JSON, written whole (:func:`write_atomic`)."""
    text = json.dumps(value, indent=2, sort_keys=True, default=default) + "\n"
    write_atomic(path, lambda f: f.write(text.encode("utf-8")))


def write_text_atomic(path: Path, text: str) -> None:
    """``text`` as UTF-8, written whole (:func:`write_atomic`)."""
    write_atomic(path, lambda f: f.write(text.encode("utf-8")))


def write_atomic(path: Path, write: Callable[[BinaryIO], Any]) -> None:
    """``write(file)`` into a temporary file beside ``path``, fsync'ed, then renamed over
    it: ``path`` is the old file or the new one, and nothing is left when a step fails."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_error(path, exc) from None


def append_line(path: Path, line: str) -> None:
    """Append ``line`` (ending in a newline) to ``path``: one write, flush and fsync; when
    one fails the file is cut back to its size before (what a reader sees is unchanged)."""
    size = path.stat().st_size if path.exists() else None
    try:
        with open(path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        _undo(path, size)
        raise write_error(path, exc) from None


def _undo(path: Path, size: int | None) -> None:
    """Cut ``path`` back to ``size`` bytes, or remove it when it did not exist (None)."""
    with contextlib.suppress(OSError):  # then a reader ignores the line without its newline
        if size is None:
            path.unlink(missing_ok=True)
        else:
            os.truncate(path, size)
