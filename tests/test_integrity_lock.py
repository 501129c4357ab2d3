"""One writer per results directory (group 4): a second run on a directory another
process holds exits 2 at once naming the holder's pid, and writes nothing; the lock of a
killed run is taken over."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from clipnav.tools.cli.main import main
from clipnav.tools.results.lock import LOCK_FILE, RunLock
from clipnav.tools.results.records import ResultsError

from tests.integrity import RANDOM, assert_refused, build_house, checksums

HOLD = (
    "import sys, time\n"
    "from clipnav.tools.results.lock import RunLock\n"
    "lock = RunLock(sys.argv[1]); lock.acquire()\n"
    "print('held', flush=True); time.sleep(120)\n"
)


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_lock"))


@pytest.fixture
def holder(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], Path]]:
    """Another process holding the lock of ``tmp_path / "results"``."""
    out = tmp_path / "results"
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    yield proc, out
    if proc.poll() is None:
        proc.kill()
    proc.wait()


def test_a_second_run_on_a_held_directory_exits_2_naming_the_holder(
    house: Path,
    holder: tuple[subprocess.Popen[str], Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    proc, out = holder
    args = ["eval", "--scene", str(house), "--out", str(out), *RANDOM]
    t0 = time.monotonic()
    assert_refused(
        capsys,
        args,
        [f"{out} is being written by another clipnav run (pid {proc.pid})", "another --out"],
        inputs=[house, out],
    )
    assert time.monotonic() - t0 < 30  # at once: no episode was run first
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]


def test_the_lock_of_a_killed_run_is_taken_over(
    house: Path,
    holder: tuple[subprocess.Popen[str], Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    proc, out = holder
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (out / LOCK_FILE).read_text().strip() == str(proc.pid)  # left behind
    before = checksums(house)
    assert main(["eval", "--scene", str(house), "--out", str(out), *RANDOM]) == 0
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2
    assert not (out / LOCK_FILE).exists()  # let go when the run ended
    assert checksums(house) == before


def test_the_lock_is_one_per_process_and_let_go(tmp_path: Path) -> None:
    out = tmp_path / "results"
    with RunLock(out):
        assert (out / LOCK_FILE).read_text() == f"{os.getpid()}\n"
        with pytest.raises(ResultsError, match=rf"another clipnav run \(pid {os.getpid()}\)"):
            RunLock(out).acquire()  # a second open file description of the same file
    assert not (out / LOCK_FILE).exists()
    with RunLock(out):  # free again
        pass
