"""A machine without network for a test: every socket connection is recorded and refused.

``no_network(monkeypatch, refuse=SocketOpened)`` replaces ``socket.create_connection``
and ``socket.socket.connect`` (and ``connect_ex``); a test that must open no socket at all
checks that the returned list stays empty (and :class:`SocketOpened` is not an OSError, so
code that treats a failed connection as "offline" cannot swallow it).

:func:`run_guarded` runs the real `clipnav` command in a process of its own the same way
(a ``sitecustomize`` on ``PYTHONPATH`` refuses every connection and name lookup), with an
empty home and caches, and says which heavy modules that process imported.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest


class SocketOpened(AssertionError):
    """A connection was attempted where none may be."""


def no_network(
    monkeypatch: pytest.MonkeyPatch, refuse: type[BaseException] = SocketOpened
) -> list[Any]:
    """Refuse every connection with ``refuse`` (e.g. OSError for "network unreachable");
    returns the list of addresses that were tried."""
    tried: list[Any] = []

    def create_connection(address: Any, *args: Any, **kwargs: Any) -> socket.socket:
        tried.append(address)
        raise refuse(f"no network in this test: connection to {address}")

    def connect(self: socket.socket, address: Any) -> None:
        tried.append(address)
        raise refuse(f"no network in this test: connection to {address}")

    monkeypatch.setattr(socket, "create_connection", create_connection)
    monkeypatch.setattr(socket.socket, "connect", connect)
    monkeypatch.setattr(socket.socket, "connect_ex", connect)
    return tried


HEAVY = ("torch", "open_clip", "mujoco", "scipy", "trimesh", "rerun")
"""Modules whose import costs seconds."""
GUARD = f"""
import atexit, json, os, socket, sys

_tried = []

def _refuse(*args, **kwargs):
    _tried.append(list(args[1] if isinstance(args[0], socket.socket) else args[0]))
    raise OSError(101, "network unreachable (test guard)")

def _lookup(host, port, *args, **kwargs):
    _tried.append([host, port])
    raise socket.gaierror(-2, "Name or service not known (test guard)")

socket.create_connection = _refuse
socket.socket.connect = _refuse
socket.socket.connect_ex = _refuse
socket.getaddrinfo = _lookup

@atexit.register
def _report():
    heavy = sorted(m for m in {HEAVY!r} if m in sys.modules)
    line = json.dumps({{"argv": sys.argv, "tried": _tried, "heavy": heavy}})
    with open(os.environ["CLIPNAV_GUARD_LOG"], "a") as f:
        f.write(line + chr(10))
"""
"""The ``sitecustomize`` of :func:`run_guarded` (one JSON line per process at exit)."""


def clipnav_command() -> list[str]:
    """The installed `clipnav` script beside this Python, else ``python -m``."""
    script = Path(sys.executable).parent / "clipnav"
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-m", "clipnav.tools.cli.main"]


def run_guarded(args: list[str], tmp: Path, hub_offline: bool) -> tuple[int, str, dict[str, Any]]:
    """Run `clipnav ARGS` with an empty home and caches (``TMP/home``), every connection
    refused: (exit status, stderr then stdout, what the guard saw in the command's own
    process: ``tried``, the addresses it tried, and ``heavy``, the :data:`HEAVY` modules
    it imported). ``hub_offline``: ``HF_HUB_OFFLINE=1`` set, else unset."""
    guard = tmp / "guard"
    guard.mkdir(exist_ok=True)
    (guard / "sitecustomize.py").write_text(GUARD)
    home, log = tmp / "home", tmp / "guard.jsonl"
    shutil.rmtree(home, ignore_errors=True)
    home.mkdir()
    log.unlink(missing_ok=True)
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("HF_", "HUGGINGFACE_", "CLIPNAV_", "TORCH_HOME"))
        and k.lower() not in ("http_proxy", "https_proxy", "all_proxy", "no_proxy")
    }
    env.update(
        HOME=str(home),
        HF_HOME=str(home / "hf"),
        XDG_CACHE_HOME=str(home / "cache"),
        PYTHONPATH=os.pathsep.join(filter(None, [str(guard), env.get("PYTHONPATH")])),
        CLIPNAV_GUARD_LOG=str(log),
    )
    if hub_offline:
        env["HF_HUB_OFFLINE"] = "1"
    done = subprocess.run(
        clipnav_command() + args, env=env, capture_output=True, text=True, timeout=120
    )
    seen = [json.loads(line) for line in log.read_text().splitlines()]
    [own] = [s for s in seen if s["argv"][0] != "-c"]  # not a probe the command started
    return done.returncode, done.stderr + done.stdout, own
