"""One writer per results directory (group 4): a second run on a directory another
process holds exits 2 at once naming the holder's pid, and writes nothing; two runs
started together on one directory: one runs, the other exits 2; the lock of a killed run
is taken over."""

from __future__ import annotations

import json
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


RACE = (
    "import sys, time, pathlib\n"
    "from clipnav.tools.results.lock import RunLock\n"
    "go, ready = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])\n"
    "acquire = RunLock.acquire\n"
    "def at_the_gate(self):\n"
    "    ready.touch()\n"
    "    while not go.exists():\n"
    "        time.sleep(0.002)\n"
    "    acquire(self)\n"
    "    time.sleep(1.5)\n"
    "RunLock.acquire = at_the_gate\n"
    "from clipnav.tools.cli.main import main\n"
    "sys.exit(main(sys.argv[3:]))\n"
)
"""`clipnav eval` whose lock is taken at a gate: each process runs its preflight, waits at
the gate, and both go for the lock when it opens; the winner then holds it 1.5 s before
it runs its episodes (so the loser surely finds it held, however loaded the machine)."""


def test_two_evals_started_together_one_runs_and_the_other_exits_2_at_once(
    house: Path, tmp_path: Path
) -> None:
    out, go = tmp_path / "results", tmp_path / "go"
    args = ["eval", "--scene", str(house), "--out", str(out), *RANDOM]
    ready = [tmp_path / f"ready_{i}" for i in range(2)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", RACE, str(go), str(r), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for r in ready
    ]
    try:
        deadline = time.monotonic() + 120
        while not all(r.exists() for r in ready):  # both past their preflight, at the gate
            assert all(p.poll() is None for p in procs), [p.communicate() for p in procs]
            assert time.monotonic() < deadline, "the evals did not reach the lock"
            time.sleep(0.01)
        go.touch()
        finished: list[subprocess.Popen[str]] = []
        while len(finished) < 2:
            finished += [p for p in procs if p not in finished and p.poll() is not None]
            assert time.monotonic() < deadline + 60, "the evals did not finish"
            time.sleep(0.01)
        outputs = {p.pid: p.communicate() for p in procs}
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    loser, winner = finished  # the loser exits while the winner still holds the lock
    assert (loser.returncode, winner.returncode) == (2, 0), outputs
    assert outputs[loser.pid][1].splitlines() == [
        f"clipnav eval: error: {out} is being written by another clipnav run "
        f"(pid {winner.pid}); wait for it to finish, or give another --out"
    ]
    assert outputs[loser.pid][0] == ""
    lines = (out / "episodes.jsonl").read_text().splitlines()
    keys = [(r["scene"], r["episode_id"]) for r in map(json.loads, lines)]
    assert sorted(keys) == [("house", "house_000"), ("house", "house_001")]  # once each
    assert not (out / LOCK_FILE).exists()
