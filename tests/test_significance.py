"""SR intervals and paired tests against hand computation."""

from __future__ import annotations

from typing import Any

import pytest
from clipnav.tools.results.significance import mcnemar_p, paired_lines, wilson_interval


def test_mcnemar_exact_against_hand_computation() -> None:
    assert mcnemar_p(0, 0) == 1.0
    assert mcnemar_p(0, 6) == pytest.approx(2 * 0.5**6)  # 0.03125
    assert mcnemar_p(5, 1) == pytest.approx(2 * 7 / 64)  # P(X <= 1), X ~ B(6, 1/2), twice
    assert mcnemar_p(1, 5) == mcnemar_p(5, 1)


def test_wilson_interval_against_hand_computation() -> None:
    # z = 1.96: 17 of 100 -> (0.17 + z^2/200 -+ z sqrt(0.17*0.83/100 + z^2/40000)) / 1.0384
    assert wilson_interval(17, 100) == pytest.approx((0.1089357, 0.2554800))
    assert wilson_interval(0, 1) == pytest.approx((0.0, 0.7934507))
    assert wilson_interval(0, 0) is None


def rec(eid: str, split: str, success: bool, status: str = "ok") -> dict[str, Any]:
    return {"scene": "s", "episode_id": eid, "split": split, "status": status,
            "metrics": {"success": success} if status == "ok" else None}  # fmt: skip


def test_paired_lines_count_only_shared_ok_episodes() -> None:
    a = [rec("1", "seen", True), rec("2", "seen", False), rec("3", "val", False),
         rec("4", "seen", True), rec("5", "seen", True)]  # fmt: skip
    b = [rec("1", "seen", False), rec("2", "seen", True), rec("3", "val", True),
         rec("4", "seen", True, "failed"), rec("6", "seen", True)]  # fmt: skip
    lines = paired_lines("A", a, "B", b).splitlines()
    # shared ok: 1, 2 (seen), 3 (val); 4 failed in B, 5 and 6 ran in one run only
    assert lines == [
        "B vs A, seen: SR +0.0 points on 2 shared episodes (1 won, 1 lost), "
        "exact McNemar p = 1.000",
        "B vs A, val: SR +100.0 points on 1 shared episodes (1 won, 0 lost), "
        "exact McNemar p = 1.000",
        "B vs A, all: SR +33.3 points on 3 shared episodes (2 won, 1 lost), "
        "exact McNemar p = 1.000",
    ]
    assert paired_lines("A", a, "B", [rec("9", "seen", True)]) == ""
