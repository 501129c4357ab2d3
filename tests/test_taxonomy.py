"""The failure taxonomy on hand-built records."""

from __future__ import annotations

from typing import Any

import pytest
from clipnav.tools.results.taxonomy import (
    LABELS,
    OUTCOMES,
    TaxonomyError,
    describe,
    gap_rows,
    outcome,
    outcome_gap,
    rows,
    stop_block,
    taxonomy,
    taxonomy_by_split,
)


def rec(
    split: str = "seen",
    success: bool = False,
    oracle: bool = False,
    reason: str = "budget",
    distance: float = 5.0,
    visible: bool = False,
) -> dict[str, Any]:
    return {
        **COMMON,
        "episode_id": "e",
        "split": split,
        "status": "ok",
        "error": None,
        "metrics": {"success": success, "oracle_success": oracle or success},
        "stop_reason": reason,
        "stop": stop_block(distance, visible, 1.5),
    }


COMMON: dict[str, Any] = {
    "scene": "s", "navigator": "n", "trajectory": [], "decisions": [], "timings": {}, "seed": 0
}  # fmt: skip
FAILED = {**COMMON, "episode_id": "f", "split": "unseen", "status": "failed", "error": "boom",
          "metrics": None}  # fmt: skip


@pytest.mark.parametrize(
    ("record", "expected"),
    [
        (rec(success=True, reason="activity_grounded", distance=1.0, visible=True), "success"),
        (rec(reason="activity_grounded", distance=2.9, visible=True), "near_short"),
        (rec(reason="activity_grounded", distance=3.1, visible=True), "wrong_place"),
        (rec(reason="activity_grounded", distance=2.0, visible=False), "wrong_place"),
        (rec(reason="budget", distance=2.5, visible=True), "near_short"),
        (rec(reason="budget", oracle=True), "passed_goal"),
        # passed the goal, then stopped elsewhere: no stop decision at the goal
        (rec(reason="activity_grounded", oracle=True, distance=4.0), "passed_goal"),
        (rec(reason="no_waypoint", oracle=True), "passed_goal"),
        # stopped near after passing the goal: a stop decision near it, short
        (rec(reason="activity_grounded", oracle=True, distance=2.0, visible=True), "near_short"),
        (rec(reason="max_decisions"), "never_reached"),
        (rec(reason="no_waypoint"), "no_waypoint"),
        (FAILED, "error"),
    ],
)
def test_outcome_of_each_kind(record: dict[str, Any], expected: str) -> None:
    assert outcome(record) == expected


def test_counts_fractions_and_stop_distances_per_split() -> None:
    records = [
        rec(success=True, reason="activity_grounded", distance=1.0, visible=True),
        rec(reason="activity_grounded", distance=2.0, visible=True),
        rec(reason="budget", oracle=True, distance=6.0),
        rec(split="unseen", reason="budget", distance=4.0),
        FAILED,
    ]
    table = taxonomy_by_split(records)
    assert table is not None
    assert list(table) == ["seen", "unseen", "all"]
    seen = table["seen"]
    assert seen.count == 3
    assert seen.counts == {
        **dict.fromkeys(OUTCOMES, 0),
        "success": 1,
        "near_short": 1,
        "passed_goal": 1,
    }
    assert seen.fraction("near_short") == pytest.approx(1 / 3)
    assert seen.stop_distance_mean == pytest.approx(3.0)
    assert seen.stop_distance_median == pytest.approx(2.0)
    unseen = table["unseen"]
    assert unseen.counts["never_reached"] == 1 and unseen.counts["error"] == 1
    assert unseen.stop_distance_mean == pytest.approx(4.0)  # failed episodes have none
    assert sum(table["all"].counts.values()) == 5
    header, first, *_ = rows(table)
    assert header[:3] == ["Split", "N", "Success %"]
    assert first[:4] == ["seen", "3", "33.3", "33.3"]
    assert first[-2:] == ["3.00", "2.00"]


def test_empty_split_has_no_distances() -> None:
    t = taxonomy([FAILED])
    assert t.counts["error"] == 1
    assert t.stop_distance_mean is None and t.stop_distance_median is None
    assert taxonomy([]).fraction("success") is None


def test_old_records_without_stop_block() -> None:
    old = rec()
    del old["stop"]
    assert taxonomy_by_split([old, FAILED]) is None
    with pytest.raises(TaxonomyError, match=r"has no stop\.\['distance_to_target'"):
        outcome(old)


def _with_ne(record: dict[str, Any], ne: float) -> dict[str, Any]:
    return {**record, "metrics": {**record["metrics"], "ne": ne}}


def test_describe_says_the_outcome_and_where_it_stopped() -> None:
    near = _with_ne(rec(reason="activity_grounded", distance=1.62, visible=True), 0.75)
    assert describe(near, "sofa") == (
        "near, short: stopped 0.75 m from the goal point, outside the sofa's success region "
        "(1.62 m from its footprint, in view; success: within 1.5 m, in view)"
    )
    ok = _with_ne(rec(success=True, reason="activity_grounded", distance=0.34, visible=True), 1.41)
    assert describe(ok, "plant") == (
        "success: stopped 1.41 m from the goal point, within the plant's success region "
        "(0.34 m from it, in view)"
    )
    budget = _with_ne(rec(reason="budget", distance=8.07), 9.56)
    assert describe(budget, "wardrobe") == (
        "never near: the navigator's decision budget ran out without meeting the success "
        "condition; stopped 9.56 m from the goal point, outside the wardrobe's success region "
        "(8.07 m from its footprint, not in view; success: within 1.5 m, in view)"
    )
    passed = _with_ne(rec(reason="max_decisions", oracle=True, distance=3.0), 3.5)
    assert describe(passed, None).startswith(
        "passed goal, no stop: met the success condition on the way, but the runner's decision "
        "cap ran out elsewhere; stopped 3.50 m from the goal point, outside the goal point's "
        "1.5 m success radius"
    )
    wrong = _with_ne(rec(reason="activity_grounded", distance=5.0), 5.2)
    assert describe(wrong, "sink").startswith(
        "stopped, wrong place: the navigator stopped (activity_grounded) 5.20 m from the goal "
        "point, never having met the success condition"
    )
    assert describe(FAILED) == "error: the episode raised: boom"


def test_labels_name_the_three_ways_to_miss() -> None:
    assert LABELS["passed_goal"] == "Passed goal, no stop"
    assert LABELS["wrong_place"] == "Stopped, wrong place"
    assert LABELS["never_reached"] == "Never near"


def test_outcome_gap_in_points_by_hand() -> None:
    oracle = taxonomy(
        [
            rec(success=True, reason="activity_grounded", distance=1.0, visible=True),
            rec(success=True, reason="activity_grounded", distance=1.0, visible=True),
            rec(success=True, reason="activity_grounded", distance=1.0, visible=True),
            rec(reason="max_decisions"),
        ]
    )  # success 3/4, never near 1/4
    learned = taxonomy(
        [
            rec(success=True, reason="activity_grounded", distance=1.0, visible=True),
            rec(reason="budget", oracle=True),
            rec(reason="activity_grounded", distance=6.0),
            rec(reason="activity_grounded", distance=6.0),
            rec(reason="max_decisions"),
        ]
    )  # success 1/5, passed goal 1/5, wrong place 2/5, never near 1/5
    gap = outcome_gap(oracle, learned)
    assert gap["success"] == pytest.approx(100 * (1 / 5 - 3 / 4))  # -55.0
    assert gap["passed_goal"] == pytest.approx(20.0)
    assert gap["wrong_place"] == pytest.approx(40.0)
    assert gap["never_reached"] == pytest.approx(100 * (1 / 5 - 1 / 4))  # -5.0
    assert gap["error"] == 0.0
    assert outcome_gap(oracle, taxonomy([]))["success"] is None
    table = gap_rows({"seen": oracle, "all": oracle}, {"seen": learned, "all": learned})
    assert table[0] == ["Outcome", "seen", "all"]
    assert table[1] == ["Success", "-55.0", "-55.0"]
    assert table[OUTCOMES.index("wrong_place") + 1] == ["Stopped, wrong place", "+40.0", "+40.0"]
    assert table[OUTCOMES.index("never_reached") + 1] == ["Never near", "-5.0", "-5.0"]
