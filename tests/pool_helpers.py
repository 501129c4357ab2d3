"""Jobs for worker-pool tests, importable by spawned worker processes."""

from __future__ import annotations

import os
from pathlib import Path


def die_once(job: tuple[str, int, int]) -> int:
    """``k * 10``, except that the worker rendering job ``die`` exits without a word the
    first time (a marker file in ``folder`` remembers)."""
    folder, k, die = job
    marker = Path(folder) / f"died_{k}"
    if k == die and not marker.exists():
        marker.touch()
        os._exit(1)
    return k * 10


def always_die(job: tuple[str, int, int]) -> int:
    os._exit(1)
