"""Navigation metrics: SR, OSR, SPL, NE, PL, DTW / nDTW / SDTW, RCS (pure functions).

Standard definitions (``/work/shared/FORMATS.md``, "Metrics"):

- SR: fraction of episodes whose STOP position is a success.
- OSR: fraction whose trajectory passed within the success condition at any point.
- SPL (Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents"):
  ``S * l / max(p, l)``.
- NE: distance from the stop position to the goal (geodesic; computed by the caller).
- PL: length of the path actually travelled.
- nDTW (Ilharco et al. 2019, "General Evaluation for Instruction Conditioned Navigation
  using Dynamic Time Warping"): ``exp(-DTW(Q, R) / (|R| * d_th))``; SDTW = ``S * nDTW``.
- RCS (Dorbala et al. 2022, CLIP-Nav): ``|Seen - Unseen| / max(Seen, Unseen) * 100``.

Positions are metres in the world frame. Continuous trajectories are sampled densely in
time while reference paths are sparse, and nDTW divides by the number of reference points
``|R|``, so :func:`episode_metrics` resamples both at the same arc-length spacing
(:data:`DTW_SPACING`, 0.25 m) with :func:`resample_polyline` before DTW.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.geometry import polyline_length

DTW_SPACING = 0.25
"""Metres between resampled points of trajectory and reference before DTW."""

EPISODE_KEYS: tuple[str, ...] = ("success", "oracle_success", "spl", "ne", "pl", "ndtw", "sdtw")
"""Per-episode metric keys that :func:`aggregate` averages."""


class MetricError(ClipNavError, ValueError):
    """A metric was given an empty, non-finite, negative or wrongly shaped input."""


def _points(points: Any, name: str, dims: tuple[int, ...] = (2, 3)) -> np.ndarray:
    """Validate a (N, D) float array of points, N >= 1, D in ``dims``."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in dims or len(pts) == 0:
        raise MetricError(
            f"{name} must be an (N, D) array with N >= 1 and D in {dims}, got shape {pts.shape}"
        )
    if not np.all(np.isfinite(pts)):
        raise MetricError(f"{name} contains non-finite values")
    return pts


def _length(value: float, name: str) -> float:
    """Validate a finite, non-negative length in metres."""
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise MetricError(f"{name} must be a finite length >= 0 metres, got {value!r}")
    return v


def path_length(trajectory: Any) -> float:
    """PL: sum of segment lengths of a (N, 2) or (N, 3) trajectory, metres.

    ``PL = sum_i ||q_{i+1} - q_i||``; 0 for a single point (no movement).
    """
    return polyline_length(_points(trajectory, "trajectory"))


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length of one episode (Anderson et al. 2018).

    ``SPL = S * l / max(p, l)`` with ``l`` the shortest-path length start->goal and ``p`` the
    length travelled (metres). A travelled path shorter than ``l`` (possible when the
    continuous path cuts a grid geodesic's corners) gives 1.

    Edge case ``l = 0`` (the start already satisfies the goal): the formula is 0/0 when the
    agent also did not move. We define SPL = 1 there (it took the shortest path, of length 0);
    if it moved (``p > 0``) the formula itself gives ``0 / p = 0``.
    """
    l_ = _length(shortest, "shortest")
    p = _length(travelled, "travelled")
    if not success:
        return 0.0
    denominator = max(p, l_)
    if denominator == 0.0:
        return 1.0
    return l_ / denominator


def dtw(query: Any, reference: Any) -> float:
    """Exact dynamic time warping cost between two (N, 2) and (M, 2) point sequences, metres.

    ``D[0, 0] = 0``, ``D[i, 0] = D[0, j] = inf``,
    ``D[i, j] = ||q_i - r_j|| + min(D[i-1, j], D[i, j-1], D[i-1, j-1])``, DTW = ``D[N, M]``
    (Ilharco et al. 2019, Eq. 1; the reference code of ``vln-metrics``). Both endpoints are
    matched, every point is matched at least once. Evaluated one anti-diagonal at a time, so
    each step is a vectorised numpy operation over cells that only depend on earlier
    diagonals; cost O(N * M) memory and time.
    """
    q = _points(query, "query", dims=(2,))
    r = _points(reference, "reference", dims=(2,))
    n, m = len(q), len(r)
    cost = np.linalg.norm(q[:, None, :] - r[None, :, :], axis=-1)  # (N, M) metres
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for k in range(2, n + m + 1):  # k = i + j on the 1-based accumulated grid
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        best = np.minimum(np.minimum(acc[i - 1, j], acc[i, j - 1]), acc[i - 1, j - 1])
        acc[i, j] = cost[i - 1, j - 1] + best
    return float(acc[n, m])


def ndtw(query: Any, reference: Any, d_th: float) -> float:
    """Normalised DTW in (0, 1]: ``exp(-DTW(Q, R) / (|R| * d_th))`` (Ilharco et al. 2019).

    ``|R|`` is the number of reference points and ``d_th`` the success distance in metres;
    identical sequences give 1. Resample both sequences at the same spacing first
    (:func:`resample_polyline`), since the value depends on how densely ``R`` is sampled.
    """
    threshold = _length(d_th, "d_th")
    if threshold == 0.0:
        raise MetricError("d_th must be > 0 metres (it is the success distance)")
    r = _points(reference, "reference", dims=(2,))
    return _ndtw(dtw(query, r), len(r), threshold)


def _ndtw(cost: float, n_reference: int, d_th: float) -> float:
    """nDTW from a DTW cost (metres), the reference's point count and ``d_th`` metres."""
    return math.exp(-cost / (n_reference * d_th))


def sdtw(success: bool, ndtw_value: float) -> float:
    """Success weighted by nDTW (Ilharco et al. 2019): ``SDTW = S * nDTW``."""
    if not 0.0 <= ndtw_value <= 1.0:
        raise MetricError(f"nDTW must lie in [0, 1], got {ndtw_value!r}")
    return float(ndtw_value) if success else 0.0


def rcs(seen: float, unseen: float) -> float:
    """Relative change in a metric between seen and unseen environments, percent (CLIP-Nav).

    ``RCS = |Seen - Unseen| / max(Seen, Unseen) * 100``; defined as 0 when both are 0.
    Works for any non-negative metric (SR, SPL, NE, ...); it says how much a method's result
    moves between environments, not in which direction.
    """
    s = _length(seen, "seen")
    u = _length(unseen, "unseen")
    top = max(s, u)
    if top == 0.0:
        return 0.0
    return abs(s - u) / top * 100.0


def resample_polyline(points: Any, spacing: float) -> np.ndarray:
    """Points at uniform arc-length spacing along a (N, D) polyline, D in {2, 3}; (K, D).

    The polyline of length ``L`` is cut into ``n = ceil(L / spacing)`` equal pieces, so the
    actual spacing is ``L / n <= spacing`` and both endpoints are kept (K = n + 1). Points lie
    on the polyline, so a corner between two samples is cut. Repeated points (a robot
    standing still) carry no arc length and vanish. A polyline of zero length gives its
    first point, shape (1, D). Callers resample query and reference at the same spacing.
    """
    pts = _points(points, "points")
    step = _length(spacing, "spacing")
    if step == 0.0:
        raise MetricError("spacing must be > 0 metres")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)  # (N-1,) metres
    keep = np.concatenate([[True], seg > 0.0])
    pts, seg = pts[keep], seg[seg > 0.0]
    total = float(seg.sum())
    if total == 0.0:
        return pts[:1].copy()
    # ceil with a relative tolerance so L = 1.0, spacing = 0.25 gives 4 pieces, not 5.
    pieces = max(1, math.ceil(total / step - 1e-9))
    arc = np.concatenate([[0.0], np.cumsum(seg)])  # (N',) strictly increasing
    targets = np.linspace(0.0, total, pieces + 1)
    out = np.stack([np.interp(targets, arc, pts[:, d]) for d in range(pts.shape[1])], axis=1)
    out[0], out[-1] = pts[0], pts[-1]
    return out


def episode_metrics(
    success: bool,
    oracle_success: bool,
    trajectory: Any,
    reference_path: Any,
    shortest_length: float,
    navigation_error: float,
    success_distance: float,
    *,
    dtw_spacing: float = DTW_SPACING,
) -> dict[str, Any]:
    """All per-episode metrics as a JSON-ready dict.

    ``trajectory`` is the (N, 2|3) path travelled (start first, stop last), metres;
    ``reference_path`` the (M, 2|3) reference or None when the episode has none (then
    ``ndtw``, ``sdtw`` and ``dtw`` are None); ``shortest_length`` and ``navigation_error``
    are geodesic metres from the caller; ``success_distance`` is nDTW's ``d_th``. Only x, y
    enter DTW; both paths are resampled at ``dtw_spacing`` metres first.

    Keys: ``success``, ``oracle_success`` (bool), ``spl``, ``ne``, ``pl``, ``ndtw``,
    ``sdtw``, ``dtw`` (metres, on the resampled paths), ``shortest`` (metres).
    """
    if success and not oracle_success:
        raise MetricError(
            "success=True but oracle_success=False: the stop position is on the trajectory, "
            "so a successful episode is also an oracle success; check the caller's oracle test"
        )
    traj = _points(trajectory, "trajectory")
    shortest = _length(shortest_length, "shortest_length")
    travelled = path_length(traj)
    out: dict[str, Any] = {
        "success": bool(success),
        "oracle_success": bool(oracle_success),
        "spl": spl(success, shortest, travelled),
        "ne": _length(navigation_error, "navigation_error"),
        "pl": travelled,
        "ndtw": None,
        "sdtw": None,
        "dtw": None,
        "shortest": shortest,
    }
    if reference_path is not None:
        ref = _points(reference_path, "reference_path")
        q = resample_polyline(traj[:, :2], dtw_spacing)
        r = resample_polyline(ref[:, :2], dtw_spacing)
        cost = dtw(q, r)
        threshold = _length(success_distance, "success_distance")
        if threshold == 0.0:
            raise MetricError("success_distance must be > 0 metres (it is nDTW's d_th)")
        out["dtw"] = cost
        out["ndtw"] = _ndtw(cost, len(r), threshold)
        out["sdtw"] = sdtw(success, out["ndtw"])
    return out


def aggregate(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Means of per-episode metric dicts (keys :data:`EPISODE_KEYS`) over episodes.

    Returns ``{"count": n, "sr", "osr", "spl", "ne", "pl", "ndtw", "sdtw"}``; ``sr`` and
    ``osr`` are the means of ``success`` and ``oracle_success`` (fractions, not percent).
    A value of None in an episode (nDTW without a reference path) is left out of that
    metric's mean; a mean over no values is None (JSON null, never NaN).
    """
    names = {"success": "sr", "oracle_success": "osr"}
    out: dict[str, Any] = {"count": len(records)}
    for key in EPISODE_KEYS:
        values = []
        for i, rec in enumerate(records):
            if key not in rec:
                raise MetricError(
                    f"episode metrics #{i} lack key {key!r}; expected keys {list(EPISODE_KEYS)}"
                )
            if rec[key] is not None:
                values.append(float(rec[key]))
        out[names.get(key, key)] = float(np.mean(values)) if values else None
    return out
