"""The agent's types (sim/types.py): one definition each, importable without mujoco."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from clipnav.navigator import base
from clipnav.sim import env, render, types
from clipnav.sim.errors import ControlError

POLICY_MODULES = (
    "clipnav.navigator.base",
    "clipnav.navigator.policies.base",
    "clipnav.navigator.policies.clip_nav",
    "clipnav.navigator.policies.value_map",
    "clipnav.navigator.policies.random_walk",
)


@pytest.mark.parametrize("module", ["clipnav.sim.types", *POLICY_MODULES])
def test_importing_the_types_and_the_policies_does_not_import_mujoco(module: str) -> None:
    code = f"import sys, {module}; print('mujoco' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == ["False", "False"]


def test_each_type_is_defined_once() -> None:
    assert env.Waypoint is types.Waypoint and env.Observation is types.Observation
    assert base.Action is types.Action is env.Action
    assert render.Views is types.Views


def test_stop_is_a_singleton_and_a_waypoint_needs_finite_metres() -> None:
    assert types.Stop() is types.STOP and repr(types.STOP) == "STOP"
    assert types.Waypoint(1.0, 2.0).xy.tolist() == [1.0, 2.0]
    with pytest.raises(ControlError, match=r"Waypoint needs finite metres, got \(nan, 0.0\)"):
        types.Waypoint(math.nan, 0.0)
