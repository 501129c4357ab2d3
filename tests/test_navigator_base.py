"""Decision records: navigator data never overwrites the record's fixed keys."""

from __future__ import annotations

import pytest
from clipnav.navigator.base import FIXED_KEYS, Decision, DecisionError, decision
from clipnav.sim.geometry import Pose2D


def test_decision_data_joins_the_fixed_keys() -> None:
    d = decision(3, "waypoint", Pose2D(1.0, 2.0, 0.5), (2.0, 2.0), data={"kgs": [0.1]})
    assert d.to_json() == {
        "step": 3, "action": "waypoint", "pose": [1.0, 2.0, 0.5], "waypoint": [2.0, 2.0],
        "stop_reason": None, "kgs": [0.1],
    }  # fmt: skip


@pytest.mark.parametrize("key", FIXED_KEYS)
def test_data_naming_a_fixed_key_is_refused(key: str) -> None:
    with pytest.raises(DecisionError, match=rf"may not set the record's fixed keys \['{key}'\]"):
        decision(0, "stop", Pose2D(0.0, 0.0, 0.0), data={key: "mine"})
    d = Decision(0, "stop", (0.0, 0.0, 0.0))
    d.data[key] = "set later"
    with pytest.raises(DecisionError):
        d.to_json()
