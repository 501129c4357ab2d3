"""Per-object activity thresholds: which object an activity names, and the stop it gives."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.thresholds import activity_threshold, named_object
from clipnav.sim.errors import ConfigError
from clipnav.tools.grounding.calibrate import MIN_OBJECT_CASES, best_threshold, object_thresholds

NAMES = ("towel", "towel rack", "lamp", "sofa", "cushion", "coffee table", "table")


@pytest.mark.parametrize(
    ("phrase", "name"),
    [
        ("hang a fresh towel on the towel rack", "towel rack"),  # the longer name
        ("turn off the lamp beside the sofa", "lamp"),  # the earlier of equal length
        ("tidy the cushions on the sofa", "cushion"),  # a plural
        ("wipe the coffee table", "coffee table"),
        ("set the table.", "table"),
        ("water the green plant", None),
        ("turn off the lampshade", None),  # whole words only
    ],
)
def test_named_object(phrase, name):
    assert named_object(phrase, NAMES) == name


def test_an_activity_uses_its_objects_threshold_else_the_single_one():
    table = (("plant", 0.99), ("towel rack", 0.9))
    assert activity_threshold("water the green plant", 0.95, table) == 0.99
    assert activity_threshold("hang a towel on the towel rack", 0.95, table) == 0.9
    assert activity_threshold("make the bed", 0.95, table) == 0.95
    cfg = ClipNavConfig(ac_threshold=0.8, ac_thresholds=table)
    assert cfg.activity_threshold("Water the plant") == 0.99
    assert ClipNavConfig(ac_threshold=0.8).activity_threshold("water the plant") == 0.8


def test_a_per_object_threshold_outside_zero_one_is_refused():
    with pytest.raises(ConfigError, match=r"got \('plant', 1.5\)"):
        ClipNavConfig(ac_thresholds=(("plant", 1.5),))


def test_object_thresholds_by_hand():
    n = MIN_OBJECT_CASES
    # plant: positives score 0.9, negatives 0.7; bed: positives 0.6, negatives 0.3;
    # sofa: too few negatives for a threshold of its own
    s = np.r_[np.full(n, 0.9), np.full(n, 0.7), np.full(n, 0.6), np.full(n, 0.3), 0.8, 0.2]
    y = np.r_[np.ones(n), np.zeros(n), np.ones(n), np.zeros(n), 1, 0].astype(bool)
    obj = np.array(["plant"] * 2 * n + ["bed"] * 2 * n + ["sofa"] * 2)
    assert object_thresholds(s, y, obj) == {
        "bed": {"threshold": 0.6, "f05": 1.0, "cases": [n, 2 * n]},
        "plant": {"threshold": 0.9, "f05": 1.0, "cases": [n, 2 * n]},
    }
    # one threshold for plants and beds: 0.9 (P 1, R 0.5: F0.5 0.833) beats 0.6 (P 2/3,
    # R 1: 0.714), and never stops at a bed
    plants_and_beds = slice(0, 4 * n)
    t, f = best_threshold(s[plants_and_beds], y[plants_and_beds], beta=0.5)
    assert (t, round(f, 3)) == (0.9, 0.833)
