"""OS errors while `eval` writes its results (a full disk, a read-only file system): one
line naming the path, exit 2, every input as it was, and no new ``--out`` left behind;
a resumed run's directory is left as it was."""

from __future__ import annotations

import errno
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from clipnav.tools.cli.main import main

from tests.integrity import RANDOM, assert_refused, build_house, checksums, copy_house

ENOSPC = OSError(errno.ENOSPC, "No space left on device")
EROFS = OSError(errno.EROFS, "Read-only file system")


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_os"))


def fd_path(fd: int) -> str:
    return os.readlink(f"/proc/self/fd/{fd}")


Fault = Callable[[pytest.MonkeyPatch], None]
"""Makes one OS call fail (for one file) for the rest of the test."""


def fsync_fails(name: str, error: OSError) -> Fault:
    """``os.fsync`` of the file called ``name`` raises ``error``."""
    real = os.fsync

    def fsync(fd: int) -> None:
        if Path(fd_path(fd)).name == name:
            raise OSError(error.errno, error.strerror)
        real(fd)

    return lambda mp: mp.setattr(os, "fsync", fsync)


def write_fails(name: str, error: OSError) -> Fault:
    """``os.write`` to the file called ``name`` raises ``error``."""
    real = os.write

    def write(fd: int, data: bytes) -> int:
        if Path(fd_path(fd)).name == name:
            raise OSError(error.errno, error.strerror)
        return real(fd, data)

    return lambda mp: mp.setattr(os, "write", write)


def open_fails(name: str, error: OSError) -> Fault:
    """``os.open`` of the file called ``name`` raises ``error``."""
    real = os.open

    def open_(path: str | Path, flags: int, *args: int, **kwargs: object) -> int:
        if Path(path).name == name:
            raise OSError(error.errno, error.strerror, str(path))
        return real(path, flags, *args, **kwargs)  # type: ignore[arg-type]

    return lambda mp: mp.setattr(os, "open", open_)


NEW_OUT: dict[str, tuple[Fault, str, str]] = {
    "disk full writing run.json": (fsync_fails("run.json.tmp", ENOSPC), "run.json", "No space"),
    "disk full at the first record": (
        fsync_fails("episodes.jsonl", ENOSPC),
        "episodes.jsonl",
        "No space left on device",
    ),  # fmt: skip
    "read-only writing run.json": (
        fsync_fails("run.json.tmp", EROFS),
        "run.json",
        "Read-only file system (EROFS)",
    ),  # fmt: skip
    "read-only at the first record": (
        fsync_fails("episodes.jsonl", EROFS),
        "episodes.jsonl",
        "Read-only file system",
    ),  # fmt: skip
    "disk full writing the lock's pid": (write_fails(".lock", ENOSPC), ".lock", "(ENOSPC)"),
    "disk full making the lock file": (open_fails(".lock", ENOSPC), ".lock", "No space left"),
}


@pytest.mark.parametrize(
    "fault, name, reason", [pytest.param(*v, id=k) for k, v in NEW_OUT.items()]
)
def test_an_os_error_writing_a_new_out_leaves_nothing(
    fault: Fault,
    name: str,
    reason: str,
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    d = copy_house(house, tmp_path / "in")
    out = tmp_path / "results"
    fault(monkeypatch)
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    expected = [f"clipnav eval: error: cannot write {out / name}: ", reason]
    assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[out])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]  # no temporary file either


def test_an_os_error_resuming_leaves_the_results_as_they_were(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    d = copy_house(house, tmp_path / "in")
    out = tmp_path / "results"
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    assert main([*args, "--episodes", "house_000"]) == 0  # one episode of two recorded
    before = checksums(tmp_path)
    fsync_fails("episodes.jsonl", ENOSPC)(monkeypatch)
    capsys.readouterr()
    assert main(args) == 2
    resuming, error = capsys.readouterr().err.strip().splitlines()  # what resumes, why it stops
    assert resuming.startswith(f"resuming {out}: 1 of 2 episodes already recorded")
    assert error == (
        f"clipnav eval: error: cannot write {out / 'episodes.jsonl'}: No space left on device "
        "(ENOSPC)"
    )
    assert checksums(tmp_path) == before  # no lock left, no summary rewritten
    assert (out / "episodes.jsonl").read_text().count("\n") == 1  # the failed line cut off


@pytest.fixture
def read_only(monkeypatch: pytest.MonkeyPatch) -> Iterator[Callable[[Path], None]]:
    """chmod a directory read-only (undone at the end). Root writes in it all the same, so
    as root ``os.access`` also answers for those directories as it would for anyone else
    (no write permission): what the commands ask before they write."""
    made: list[Path] = []
    if os.geteuid() == 0:
        real = os.access

        def access(path: Any, mode: int, *args: Any, **kwargs: Any) -> bool:
            if mode & os.W_OK and Path(path).absolute() in made:
                return False
            return real(path, mode, *args, **kwargs)

        monkeypatch.setattr(os, "access", access)

    def chmod(path: Path) -> None:
        path.chmod(0o555)
        made.append(path.absolute())

    yield chmod
    for p in made:
        p.chmod(0o755)


def test_a_read_only_out_is_refused_before_anything_runs(
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    read_only: Callable[[Path], None],
) -> None:
    d = copy_house(house, tmp_path / "in")
    out = tmp_path / "results"
    out.mkdir()
    read_only(out)
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    assert_refused(capsys, args, [f"--out {out}: cannot write in it"], inputs=[tmp_path])


def test_an_out_in_a_read_only_directory_is_refused_before_anything_runs(
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    read_only: Callable[[Path], None],
) -> None:
    d = copy_house(house, tmp_path / "in")
    parent = tmp_path / "locked"
    parent.mkdir()
    read_only(parent)
    out = parent / "results"
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    expected = [f"--out {out}: cannot create it in {parent} (permission denied)"]
    assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[out])


@pytest.mark.parametrize("name", ["summary.md", "metrics_per_split.png"])
def test_an_os_error_after_the_episodes_keeps_their_records(
    name: str,
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The records are resumable, so they stay; the file that failed is not left half
    written, nor a temporary file or the lock."""
    d = copy_house(house, tmp_path / "in")
    out = tmp_path / "results"
    fsync_fails(f"{name}.tmp", ENOSPC)(monkeypatch)
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    assert_refused(capsys, args, [f"cannot write {out / name}: No space left"], [tmp_path / "in"])
    assert (out / "episodes.jsonl").read_text().count("\n") == 2
    names = {p.name for p in out.iterdir()}
    assert name not in names and not {n for n in names if n.startswith(".") or "tmp" in n}
