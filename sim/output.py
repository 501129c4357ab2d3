"""Where commands write: paths checked before the first byte is written, and outputs
replaced whole.

:func:`check_writable` says, naming the path, why a file or directory could not be made
there (a name longer than the file system allows, a dangling symbolic link, a parent that
is a file, a directory that cannot be written in) without writing anything.
:func:`check_new` refuses to replace what exists unless forced. :func:`build_beside`
gives a temporary directory next to the output and :func:`replace_dir` moves it into
place in one rename, so an output is either the old one or the new one, never a mixture.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from pathlib import Path

from clipnav.sim.errors import ClipNavError

DEFAULT_NAME_MAX = 255


def cache_root() -> Path:
    """clipnav's cache folder: ``$CLIPNAV_CACHE``, else ``$XDG_CACHE_HOME/clipnav``, else
    ``~/.cache/clipnav`` (navmaps of scene directories it does not write into)."""
    root = os.environ.get("CLIPNAV_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "clipnav"


class OutputError(ClipNavError):
    """An output path cannot be written, or would replace something without --force."""


def _nearest_existing(path: Path) -> Path:
    for parent in path.parents:
        if os.path.lexists(parent):
            return parent
    return Path(".")


def _name_max(directory: Path) -> int:
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return DEFAULT_NAME_MAX


def check_writable(path: Path, what: str = "--out") -> None:
    """OutputError unless ``path`` (absent, or present) could be written: every name fits
    the file system, no dangling link, the nearest existing parent is a directory this
    process may create entries in. Writes nothing."""
    path = Path(path)
    anchor = _nearest_existing(path)
    limit = _name_max(anchor if anchor.is_dir() else anchor.parent)
    for part in path.parts:
        size = len(part.encode("utf-8", "surrogateescape"))
        if size > limit:
            raise OutputError(
                f"{what} {str(path)[:60]}...: the name {part[:24]}... is {size} bytes, longer "
                f"than the file system allows ({limit})"
            )
    if path.is_symlink() and not path.exists():
        raise OutputError(
            f"{what} {path} is a symbolic link to {os.readlink(path)}, which does not exist"
        )
    if path.exists():
        return
    if not anchor.is_dir():
        raise OutputError(f"{what} {path}: {anchor} is a file, not a directory")
    if not os.access(anchor, os.W_OK | os.X_OK):
        reason = "read-only file system" if _read_only(anchor) else "permission denied"
        raise OutputError(f"{what} {path}: cannot create it in {anchor} ({reason})")


def _read_only(directory: Path) -> bool:
    try:
        return bool(os.statvfs(directory).f_flag & os.ST_RDONLY)
    except OSError:
        return False


def check_new(path: Path, *, force: bool, what: str = "--out") -> None:
    """OutputError when ``path`` exists (a file, or a directory that is not empty) and
    ``force`` is not set; then :func:`check_writable`."""
    path = Path(path)
    exists = path.is_file() or (path.is_dir() and any(path.iterdir()))
    if exists and not force:
        kind = "directory" if path.is_dir() else "file"
        raise OutputError(
            f"{what} {path} exists (a {kind}); pass --force to replace it whole, or choose "
            "another path"
        )
    if path.is_dir() and exists:
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise OutputError(f"{what} {path}: cannot replace it in {path.parent}")
        return
    check_writable(path, what)


def build_beside(out: Path) -> Path:
    """A new temporary directory next to ``out`` (same file system, so a rename moves it)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        return Path(tempfile.mkdtemp(prefix=f".{out.name}.building-", dir=out.parent))
    except OSError as exc:
        raise OutputError(f"cannot write beside {out}: {exc.strerror or exc}") from None


def replace_dir(tmp: Path, out: Path) -> None:
    """Move the finished directory ``tmp`` to ``out``, replacing whatever ``out`` was
    (an empty directory, or the old output when forced) in one rename."""
    tmp, out = Path(tmp), Path(out)
    old = None
    try:
        if out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        if os.path.lexists(out):
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            out.rename(old / out.name)
        tmp.rename(out)
    except OSError as exc:
        if old is not None and not os.path.lexists(out):
            (old / out.name).rename(out)  # put the old output back
        raise OutputError(f"cannot replace {out}: {exc.strerror or exc}") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def os_error(path: Path, exc: OSError) -> OutputError:
    """One line for an OSError while writing ``path`` (disk full, read-only...)."""
    name = errno.errorcode.get(exc.errno or 0, "")
    reason = exc.strerror or str(exc)
    return OutputError(f"cannot write {path}: {reason}" + (f" ({name})" if name else ""))
