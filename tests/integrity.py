"""Helpers of the integrity tests: a copy of the test house, checksums of every file
under some directories, and the CLI run in-process with its one line of error."""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main

from tests.scenes import house_episodes, write_house

RANDOM = ["--navigator", "random", "--random-steps", "2", "--no-progress"]
"""The cheapest navigator: two random waypoints, then STOP."""


def build_house(root: Path) -> Path:
    """The test house with its two episodes and its navmap cache, under ``root``."""
    d = write_house(root / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


def copy_house(house: Path, into: Path) -> Path:
    d = into / "house"
    shutil.copytree(house, d)
    return d


def checksums(*roots: Path) -> dict[str, str]:
    """sha256 of every file under ``roots`` (and the names of every directory), by path."""
    out = {}
    for root in roots:
        if root.is_file():
            out[str(root)] = hashlib.sha256(root.read_bytes()).hexdigest()
            continue
        for p in sorted(root.rglob("*")):
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def edit_json(path: Path, change: Callable[[Any], Any]) -> None:
    """Rewrite the JSON file ``path`` with ``change(data)`` (or ``data`` changed in place)."""
    data = json.loads(path.read_text())
    result = change(data)
    path.write_text(json.dumps(data if result is None else result))


def cli_error(capsys: pytest.CaptureFixture[str], args: list[str]) -> tuple[int, str]:
    """Run the CLI in-process: (exit status, its stderr's one line). Fails the test when
    stderr is not exactly one ``clipnav ...: error: `` line."""
    capsys.readouterr()
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("clipnav ") and ": error: " in err[0], err
    return rc, err[0]


def assert_refused(
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    expected: list[str],
    inputs: list[Path],
    outputs: tuple[Path, ...] | list[Path] = (),
) -> str:
    """``args`` exits 2 with one line holding every ``expected`` fragment; every file under
    ``inputs`` is unchanged and no ``outputs`` path was made."""
    before = checksums(*inputs)
    rc, line = cli_error(capsys, args)
    assert rc == 2, line
    for fragment in expected:
        assert fragment in line, (fragment, line)
    assert checksums(*inputs) == before
    for out in outputs:
        assert not out.exists(), f"{out} was made"
    return line
