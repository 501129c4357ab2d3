"""Optional extras in tests: skip without them, except where CI says they are installed."""

from __future__ import annotations

import os

import pytest


def require_ray() -> None:
    """Skip without ray (the ``[ray]`` extra), or fail where ``CLIPNAV_REQUIRE_RAY`` is
    set or ``CI=true`` (CI installs the extra: a Ray test must never skip there)."""
    if os.environ.get("CLIPNAV_REQUIRE_RAY") or os.environ.get("CI") == "true":
        import ray  # noqa: F401 - a missing ray is an error here
    else:
        pytest.importorskip("ray")
