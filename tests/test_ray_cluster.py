"""`clipnav eval --ray ADDRESS` against a real two-node cluster started as users start one
(``ray start --head``, then ``ray start --address`` for a second node): the records equal
a serial run's, with the second node killed mid-run (while its actor runs an episode,
where that comes before the last episodes: its worker may still be starting).

Ray is an optional extra: the test skips without it, except where ``CLIPNAV_REQUIRE_RAY``
is set (CI, :func:`tests.optional.require_ray`), where a missing ray fails it. Each node
has one CPU, so the two actors of ``--workers 2`` run one on each node. Ray gives nodes
this machine's own address (it refuses loopback ones), on free ports, with a temporary
directory; the nodes start without this process's ``MUJOCO_GL``, as from a shell.
Teardown ends the processes of the two nodes by their ids (``ray stop`` would end every
Ray process on the machine, not only this test's)."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import psutil
import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.episode import save_episodes
from clipnav.tools.results.store import read_records

from tests.optional import require_ray
from tests.scenes import house_episodes, write_house
from tests.test_parallel import comparable

READY = "block forever"
"""What `ray start --block` prints once its node is up."""
START_TIMEOUT_S = 90.0
RUN_TIMEOUT_S = 150.0
EPISODES = 12


def ray_command(*args: str) -> list[str]:
    """The `ray` command of this environment (what its ``bin/ray`` script runs), so that
    the nodes' workers run this Python and this clipnav."""
    return [sys.executable, "-m", "ray.scripts.scripts", *args]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Node:
    """A `ray start --block` process (its own process group) and its log."""

    proc: subprocess.Popen  # type: ignore[type-arg]
    log: Path

    @classmethod
    def start(cls, log: Path, *args: str) -> Node:
        # as from a user's shell: no GL choice of this test process
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        env["RAY_USAGE_STATS_ENABLED"] = "0"
        with log.open("w") as f:
            proc = subprocess.Popen(
                ray_command("start", *args, "--block"),
                stdout=f,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                env=env,
            )
        node = cls(proc, log)
        deadline = time.monotonic() + START_TIMEOUT_S
        while READY not in log.read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                node.kill()
                pytest.fail(f"ray start did not come up:\n{log.read_text()[-3000:]}")
            time.sleep(0.5)
        return node

    def processes(self) -> list[psutil.Process]:
        """The processes of this node: `ray start` and every process under it (the
        raylet's workers have process groups of their own)."""
        try:
            root = psutil.Process(self.proc.pid)
            return [root, *root.children(recursive=True)]
        except psutil.NoSuchProcess:
            return []

    def kill(self) -> None:
        """SIGKILL to every process of the node (its raylet, workers and agents)."""
        for p in self.processes():
            with contextlib.suppress(psutil.NoSuchProcess):
                p.kill()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[str, Node, Node]]:
    """(address, head, second node) of a two-node cluster, one CPU each."""
    require_ray()
    tmp = Path(tempfile.mkdtemp(prefix="cnray", dir="/tmp"))  # short: Ray's socket paths
    port = free_port()
    head = second = None
    try:
        head = Node.start(
            tmp / "head.log",
            "--head",
            f"--port={port}",
            "--num-cpus=1",
            f"--temp-dir={tmp / 'ray'}",
            "--include-dashboard=false",
            "--disable-usage-stats",
        )
        found = re.search(r"--address='([^']+)'", head.log.read_text())
        assert found, head.log.read_text()
        address = found.group(1)
        second = Node.start(tmp / "node.log", f"--address={address}", "--num-cpus=1")
        yield address, head, second
    finally:
        for node in (second, head):
            if node is not None:
                node.kill()
        shutil.rmtree(tmp, ignore_errors=True)


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test house with twelve episodes (its two, each six times under new ids)."""
    d = write_house(tmp_path_factory.mktemp("ray_cluster") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        eps = house_episodes(d, env.navmap)
    more = [replace(e, id=f"house_{i + 2:03d}") for i, e in enumerate(eps * (EPISODES // 2 - 1))]
    save_episodes(d / "episodes.json", "house", [*eps, *more])
    return d


def clipnav_command(*args: str) -> list[str]:
    script = Path(sys.executable).with_name("clipnav")
    if script.is_file():
        return [str(script), *args]
    return [sys.executable, "-m", "clipnav.tools.cli.main", *args]


def running_actor(node: Node) -> psutil.Process | None:
    """The node's actor process while it runs an episode (Ray titles it so)."""
    for p in node.processes():
        try:
            if " ".join(p.cmdline()).startswith("ray::EpisodeActor.run"):
                return p
        except psutil.Error:
            continue
    return None


def kill_mid_run(
    node: Node,
    run: subprocess.Popen,  # type: ignore[type-arg]
    records: Path,
    deadline: float,
) -> bool:
    """Kill ``node`` once the run has written its first record, as soon as the node's
    actor runs an episode (True) or, where that does not come while episodes remain (its
    worker may still be starting), anyway (False)."""

    def written() -> int:
        return len(records.read_text().splitlines()) if records.is_file() else 0

    while written() == 0:
        assert run.poll() is None, "the run ended before its first record"
        assert time.monotonic() < deadline, "no record was written"
        time.sleep(0.1)
    while running_actor(node) is None and written() < EPISODES - 3:
        assert run.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    mid_episode = running_actor(node) is not None
    assert run.poll() is None, "the run ended before the node was killed"
    node.kill()
    return mid_episode


def test_eval_on_a_two_node_cluster_with_a_node_killed_equals_serial(
    cluster: tuple[str, Node, Node], house: Path, tmp_path: Path
) -> None:
    address, _, second = cluster
    args = ["--scene", str(house), "--navigator", "seq-clip-nav", "--scorer", "semantic"]
    args += ["--max-steps", "6", "--no-progress"]
    assert main(["eval", *args, "--out", str(tmp_path / "serial")]) == 0
    out = tmp_path / "ray"
    log = (tmp_path / "eval.log").open("w")
    run = subprocess.Popen(
        clipnav_command("eval", *args, "--ray", address, "--workers", "2", "--out", str(out)),
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + RUN_TIMEOUT_S
        mid_episode = kill_mid_run(second, run, out / "episodes.jsonl", deadline)
        rc = run.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if run.poll() is None:
            run.kill()
        log.close()
    text = (tmp_path / "eval.log").read_text()
    assert rc == 0, text
    records = read_records(out)
    assert len(records) == EPISODES and all(r["status"] == "ok" for r in records), text
    assert comparable(records) == comparable(read_records(tmp_path / "serial"))
    deaths = [d for r in records for d in r.get("worker_deaths", [])]
    if mid_episode:  # its episode was retried on the head's actor, and says so
        assert deaths and deaths[0].startswith("Ray actor process died"), text
    run_json = json.loads((out / "run.json").read_text())
    assert run_json["config"]["workers"]["backend"] == "ray"
