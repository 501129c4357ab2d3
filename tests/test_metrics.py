"""Metrics against hand-computed values (the arithmetic is in the comments)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from clipnav.tools.results.metrics import (
    NDTW_THRESHOLD,
    MetricError,
    aggregate,
    drop_repeats,
    dtw,
    dtw_points,
    episode_metrics,
    ndtw,
    path_length,
    rcs,
    resample_polyline,
    sdtw,
    spl,
)

SQRT2 = math.sqrt(2.0)


def _naive_dtw(q: np.ndarray, r: np.ndarray) -> float:
    """Textbook double loop (Ilharco et al. reference code) to check the vectorised one."""
    acc = np.full((len(q) + 1, len(r) + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, len(q) + 1):
        for j in range(1, len(r) + 1):
            best = min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
            acc[i, j] = np.linalg.norm(q[i - 1] - r[j - 1]) + best
    return float(acc[-1, -1])


# --- PL -------------------------------------------------------------------------------


def test_path_length_sums_segments() -> None:
    # 3 along x, then 4 along y: 3 + 4 = 7
    assert path_length([[0, 0], [3, 0], [3, 4]]) == pytest.approx(7.0)
    # 3-D segment (1, 2, 2): sqrt(1 + 4 + 4) = 3
    assert path_length([[0, 0, 0], [1, 2, 2]]) == pytest.approx(3.0)


def test_path_length_no_movement_is_zero() -> None:
    assert path_length([[1.0, 2.0]]) == 0.0
    assert path_length([[1.0, 2.0], [1.0, 2.0]]) == 0.0


def test_path_length_rejects_bad_shape() -> None:
    with pytest.raises(MetricError, match=r"shape \(3,\)"):
        path_length([1.0, 2.0, 3.0])
    with pytest.raises(MetricError, match="N >= 1"):
        path_length(np.zeros((0, 2)))


# --- SPL ------------------------------------------------------------------------------


def test_spl_longer_path() -> None:
    # l = 5, p = 10: 5 / max(10, 5) = 0.5
    assert spl(True, 5.0, 10.0) == pytest.approx(0.5)


def test_spl_shorter_than_geodesic_is_one() -> None:
    # l = 5, p = 4 (corner cutting): 5 / max(4, 5) = 1
    assert spl(True, 5.0, 4.0) == 1.0


def test_spl_failure_is_zero() -> None:
    assert spl(False, 5.0, 5.0) == 0.0


def test_spl_zero_shortest_path() -> None:
    # start already at the goal: did not move -> 0/0 defined as 1; moved 2 m -> 0 / 2 = 0
    assert spl(True, 0.0, 0.0) == 1.0
    assert spl(True, 0.0, 2.0) == 0.0
    assert spl(False, 0.0, 0.0) == 0.0


def test_spl_rejects_negative_and_nan() -> None:
    with pytest.raises(MetricError, match="shortest must be a finite length"):
        spl(True, -1.0, 1.0)
    with pytest.raises(MetricError, match="travelled"):
        spl(True, 1.0, float("nan"))


# --- DTW / nDTW / SDTW ----------------------------------------------------------------


def test_dtw_hand_example() -> None:
    # Q = (0,0) (1,0) (2,0), R = (0,0) (2,0). Costs |q_i - r_j|: rows [0 2], [1 1], [2 0].
    # D11 = 0, D12 = 2, D21 = 1, D22 = 1 + min(2, 1, 0) = 1, D31 = 2 + 1 = 3,
    # D32 = 0 + min(D22 = 1, D31 = 3, D21 = 1) = 1  ->  DTW = 1
    q = [[0, 0], [1, 0], [2, 0]]
    r = [[0, 0], [2, 0]]
    assert dtw(q, r) == pytest.approx(1.0)
    # nDTW = exp(-1 / (|R| = 2 * d_th = 1)) = exp(-0.5)
    assert ndtw(q, r, 1.0) == pytest.approx(math.exp(-0.5))
    # swapped roles: DTW is symmetric but |R| is now 3: exp(-1 / 3)
    assert ndtw(r, q, 1.0) == pytest.approx(math.exp(-1.0 / 3.0))


def test_ndtw_identical_paths_is_one() -> None:
    r = [[0, 0], [1, 0], [1, 1], [2, 1]]
    assert dtw(r, r) == 0.0
    assert ndtw(r, r, 3.0) == 1.0


def test_dtw_parallel_offset() -> None:
    # Q = R shifted by 1 m in y; every cell costs >= 1 and a warping path has >= 3 cells, the
    # diagonal costs exactly 3  ->  DTW = 3, nDTW(d_th = 2) = exp(-3 / (3 * 2)) = exp(-0.5)
    r = np.array([[0, 0], [1, 0], [2, 0]], dtype=float)
    q = r + [0.0, 1.0]
    assert dtw(q, r) == pytest.approx(3.0)
    assert ndtw(q, r, 2.0) == pytest.approx(math.exp(-0.5))


def test_dtw_no_movement() -> None:
    # the agent never left (0,0): it is matched to every reference point: 0 + 1 + 2 = 3
    q = [[0, 0]]
    r = [[0, 0], [1, 0], [2, 0]]
    assert dtw(q, r) == pytest.approx(3.0)
    assert ndtw(q, r, 1.0) == pytest.approx(math.exp(-1.0))


def test_dtw_agent_overshoots_reference() -> None:
    # Q goes to x = 3, R stops at x = 1: q2 = (2,0) and q3 = (3,0) both map to r1 = (1,0),
    # costing 1 + 2 = 3 (the first two points match exactly)
    q = [[0, 0], [1, 0], [2, 0], [3, 0]]
    r = [[0, 0], [1, 0]]
    assert dtw(q, r) == pytest.approx(3.0)
    assert ndtw(q, r, 3.0) == pytest.approx(math.exp(-3.0 / 6.0))


def test_dtw_matches_naive_double_loop() -> None:
    rng = np.random.default_rng(0)
    for n, m in [(1, 1), (1, 5), (7, 1), (6, 9), (13, 4)]:
        q, r = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
        assert dtw(q, r) == pytest.approx(_naive_dtw(q, r), rel=1e-12)


def test_dtw_rejects_3d_and_empty() -> None:
    with pytest.raises(MetricError, match="query"):
        dtw(np.zeros((3, 3)), np.zeros((2, 2)))
    with pytest.raises(MetricError, match="reference"):
        dtw(np.zeros((3, 2)), np.zeros((0, 2)))
    with pytest.raises(MetricError, match="d_th must be > 0"):
        ndtw([[0, 0]], [[0, 0]], 0.0)


def test_sdtw_is_success_times_ndtw() -> None:
    assert sdtw(True, 0.6) == 0.6
    assert sdtw(False, 0.6) == 0.0
    with pytest.raises(MetricError, match="nDTW must lie in"):
        sdtw(True, 1.5)


# --- RCS ------------------------------------------------------------------------------


def test_rcs_hand_values() -> None:
    # |0.5 - 0.25| / 0.5 * 100 = 50, in either order
    assert rcs(0.5, 0.25) == pytest.approx(50.0)
    assert rcs(0.25, 0.5) == pytest.approx(50.0)
    # |0.4 - 0| / 0.4 * 100 = 100
    assert rcs(0.4, 0.0) == pytest.approx(100.0)
    assert rcs(0.3, 0.3) == 0.0


def test_rcs_zero_over_zero_is_zero() -> None:
    assert rcs(0.0, 0.0) == 0.0


def test_rcs_rejects_negative() -> None:
    with pytest.raises(MetricError, match="unseen"):
        rcs(0.5, -0.1)


# --- resampling -----------------------------------------------------------------------


def test_resample_straight_line() -> None:
    # 1 m at 0.25 m: 4 pieces, 5 points
    out = resample_polyline([[0, 0], [1, 0]], 0.25)
    np.testing.assert_allclose(out, [[0, 0], [0.25, 0], [0.5, 0], [0.75, 0], [1, 0]])


def test_resample_keeps_corner_when_spacing_divides() -> None:
    # L-shape of 2 m at 0.5 m (and at 0.6 m: ceil(2 / 0.6) = 4 pieces of 0.5 m)
    expected = [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]]
    for spacing in (0.5, 0.6):
        np.testing.assert_allclose(resample_polyline([[0, 0], [1, 0], [1, 1]], spacing), expected)


def test_resample_cuts_corner_otherwise() -> None:
    # 2 m at 0.75 m: ceil(2.67) = 3 pieces of 2/3 m: s = 0, 2/3, 4/3, 2
    out = resample_polyline([[0, 0], [1, 0], [1, 1]], 0.75)
    np.testing.assert_allclose(out, [[0, 0], [2 / 3, 0], [1, 1 / 3], [1, 1]])


def test_resample_drops_repeated_points_and_zero_length() -> None:
    out = resample_polyline([[0, 0], [0, 0], [1, 0], [1, 0]], 0.5)
    np.testing.assert_allclose(out, [[0, 0], [0.5, 0], [1, 0]])
    np.testing.assert_allclose(resample_polyline([[1, 1], [1, 1]], 0.25), [[1, 1]])


def test_resample_rejects_zero_spacing() -> None:
    with pytest.raises(MetricError, match="spacing must be > 0"):
        resample_polyline([[0, 0], [1, 0]], 0.0)


# --- per episode and aggregate --------------------------------------------------------


def test_episode_metrics_hand_example() -> None:
    # Q = (0,0) (0,1) (1,1), R = (0,0) (1,0) (1,1); unit segments so spacing 1 keeps them.
    # costs: q0 [0 1 r2], q1 [1 r2 1], q2 [r2 1 0] (r2 = sqrt 2)
    # D11 0, D12 1, D13 1+r2, D21 1, D22 r2, D23 1+min(1+r2, r2, 1) = 2,
    # D31 r2+1, D32 1+min(r2, r2+1, 1) = 2, D33 0+min(2, 2, r2) = r2  ->  DTW = sqrt 2
    m = episode_metrics(
        success=True,
        oracle_success=True,
        trajectory=[[0, 0], [0, 1], [1, 1]],
        reference_path=[[0, 0], [1, 0], [1, 1]],
        shortest_length=1.5,
        navigation_error=0.3,
        ndtw_threshold=1.0,
        dtw_spacing=1.0,
    )
    assert m["pl"] == pytest.approx(2.0)
    assert m["spl"] == pytest.approx(0.75)  # 1.5 / max(2, 1.5)
    assert m["dtw"] == pytest.approx(SQRT2)
    assert m["ndtw"] == pytest.approx(math.exp(-SQRT2 / 3.0))  # |R| = 3, d_th = 1
    assert m["sdtw"] == pytest.approx(m["ndtw"])
    assert m["ne"] == 0.3 and m["shortest"] == 1.5
    assert m["success"] is True and m["oracle_success"] is True


def test_episode_metrics_dense_trajectory_same_as_sparse() -> None:
    # the same straight 2 m walk sampled every 1 cm or only at its ends: after resampling at
    # 0.25 m both equal the reference, nDTW = 1
    dense = np.stack([np.linspace(0, 2, 201), np.zeros(201)], axis=1)
    m = episode_metrics(True, True, dense, [[0, 0], [2, 0]], 2.0, 0.0)
    assert m["ndtw"] == pytest.approx(1.0)
    assert m["spl"] == pytest.approx(1.0)


def test_ndtw_at_the_fields_three_metres_whatever_the_radius() -> None:
    # the hand example above (DTW = sqrt 2, |R| = 3) at the default d_th = 3 m
    m = episode_metrics(
        True, True, [[0, 0], [0, 1], [1, 1]], [[0, 0], [1, 0], [1, 1]], 1.5, 0.3, dtw_spacing=1.0
    )
    assert NDTW_THRESHOLD == 3.0
    assert m["ndtw"] == pytest.approx(math.exp(-SQRT2 / (3 * 3.0)))
    assert m["sdtw"] == m["ndtw"]
    failed = episode_metrics(
        False, True, [[0, 0], [0, 1], [1, 1]], [[0, 0], [1, 0], [1, 1]], 1.5, 2.0, dtw_spacing=1.0
    )
    assert failed["ndtw"] == m["ndtw"] and failed["sdtw"] == 0.0


def _vlnce_ndtw(positions: list[list[float]], gt_locations: list[list[float]]) -> float:
    """VLN-CE's NDTW measure written out: positions appended unless equal to the last one,
    exact DTW with Euclidean cost, exp(-DTW / (len(gt) * 3.0))."""
    locations: list[list[float]] = []
    for p in positions:
        if not locations or p != locations[-1]:
            locations.append(p)
    cost = _naive_dtw(np.asarray(locations, float), np.asarray(gt_locations, float))
    return math.exp(-cost / (len(gt_locations) * 3.0))


def test_as_given_is_vlnce_on_the_sequences_as_given() -> None:
    # repeats (turning in place) dropped: Q = (0,0) (0,1) (1,1) against R as given ->
    # DTW = sqrt 2 (hand example above), nDTW = exp(-sqrt 2 / (3 * 3))
    walk = [[0, 0], [0, 0], [0, 1], [0, 1], [0, 1], [1, 1]]
    ref = [[0, 0], [1, 0], [1, 1]]
    m = episode_metrics(True, True, walk, ref, 2.0, 0.0, ndtw_points="as-given")
    assert m["dtw"] == pytest.approx(SQRT2)
    assert m["ndtw"] == pytest.approx(math.exp(-SQRT2 / 9.0))
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = np.round(rng.uniform(0, 5, (int(rng.integers(1, 9)), 2)), 1)
        q = np.repeat(q, rng.integers(1, 3, len(q)), axis=0)  # some consecutive repeats
        r = np.round(rng.uniform(0, 5, (int(rng.integers(1, 7)), 2)), 1)
        ours = episode_metrics(False, False, q, r, 1.0, 1.0, ndtw_points="as-given")["ndtw"]
        assert ours == pytest.approx(_vlnce_ndtw(q.tolist(), r.tolist()), rel=1e-12)


def test_steps_and_as_given_differ_on_a_sparse_reference() -> None:
    # a straight 2 m walk recorded at 0, 1, 2 m against a reference of its two ends:
    # as given, the middle point costs 1 m: nDTW = exp(-1 / (2 * 3)); at 0.25 m steps
    # both are the same 9 points: nDTW = 1
    walk, ref = [[0, 0], [1, 0], [2, 0]], [[0, 0], [2, 0]]
    as_given = episode_metrics(True, True, walk, ref, 2.0, 0.0, ndtw_points="as-given")
    assert as_given["ndtw"] == pytest.approx(math.exp(-1.0 / 6.0))
    assert episode_metrics(True, True, walk, ref, 2.0, 0.0)["ndtw"] == pytest.approx(1.0)
    q, r = dtw_points(walk, ref)
    assert len(q) == len(r) == 9
    with pytest.raises(MetricError, match=r"unknown nDTW points 'dense'; choose from \('steps'"):
        dtw_points(walk, ref, "dense")  # type: ignore[arg-type]


def test_drop_repeats_keeps_order_and_first_points() -> None:
    out = drop_repeats([[0, 0], [0, 0], [1, 0], [0, 0], [0, 0]])
    np.testing.assert_array_equal(out, [[0, 0], [1, 0], [0, 0]])
    np.testing.assert_array_equal(drop_repeats([[2, 3]]), [[2, 3]])


def test_episode_metrics_without_reference() -> None:
    m = episode_metrics(False, True, [[0, 0], [1, 0]], None, 3.0, 2.0)
    assert m["ndtw"] is None and m["sdtw"] is None and m["dtw"] is None
    assert m["spl"] == 0.0 and m["pl"] == 1.0


def test_episode_metrics_success_implies_oracle() -> None:
    with pytest.raises(MetricError, match="also an oracle success"):
        episode_metrics(True, False, [[0, 0]], None, 0.0, 0.0)


def test_aggregate_means() -> None:
    records = [
        {"success": True, "oracle_success": True, "spl": 0.75, "ne": 0.3, "pl": 2.0,
         "ndtw": 0.6, "sdtw": 0.6},
        {"success": False, "oracle_success": True, "spl": 0.0, "ne": 4.0, "pl": 5.0,
         "ndtw": None, "sdtw": None},
    ]  # fmt: skip
    out = aggregate(records)
    # SR 1/2, OSR 2/2, SPL 0.75/2, NE 4.3/2, PL 7/2; nDTW and SDTW over the one value
    assert out == pytest.approx(
        {"count": 2, "sr": 0.5, "osr": 1.0, "spl": 0.375, "ne": 2.15, "pl": 3.5,
         "ndtw": 0.6, "sdtw": 0.6}
    )  # fmt: skip


def test_aggregate_empty_and_missing_key() -> None:
    out = aggregate([])
    assert out["count"] == 0 and out["sr"] is None and out["ndtw"] is None
    with pytest.raises(MetricError, match="lack key 'spl'"):
        aggregate([{"success": True, "oracle_success": True}])
