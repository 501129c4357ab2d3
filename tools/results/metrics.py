"""Navigation metrics: SR, OSR, SPL, NE, PL, DTW / nDTW / SDTW, RCS (pure functions).

Definitions as the field computes them (docs/METRICS.md gives each with its source):

- SR: fraction of episodes whose STOP position is a success; OSR: fraction whose
  trajectory met the success condition at some point. The condition is decided by the
  caller (:mod:`tools.evaluation.success`) as habitat-lab's ``Success`` and VLN-CE's
  ``OracleSuccess`` do: ``distance < radius`` (strictly).
- SPL (Anderson et al. 2018, "On Evaluation of Embodied Navigation Agents"):
  ``S * l / max(p, l)``.
- NE: distance from the stop position to the goal (geodesic; computed by the caller).
- PL: length of the path actually travelled.
- nDTW (Ilharco et al. 2019, "General Evaluation for Instruction Conditioned Navigation
  using Dynamic Time Warping"): ``exp(-DTW(Q, R) / (|R| * d_th))`` with the field's
  ``d_th`` = 3 m (:data:`NDTW_THRESHOLD`, VLN-CE's and R2R's success distance) for every
  episode, whatever its own success radius; SDTW = ``S * nDTW``.
- RCS (Dorbala et al. 2022, CLIP-Nav): ``|Seen - Unseen| / max(Seen, Unseen) * 100``.

Which points enter DTW (:data:`NdtwPoints`): VLN-CE's agent records one position per
action (0.25 m forward steps; turns in place repeat a position and are dropped) and its
ground-truth locations are a shortest-path follower's positions at the same steps, so both
sequences are sampled every 0.25 m of travel. A continuous robot records its position
every control sample (a few centimetres apart) and episodes store a reference of a few
corners, so ``"steps"`` (the default) samples both at VLN-CE's step
(:data:`DTW_SPACING`) with :func:`resample_polyline` first; ``"as-given"`` is VLN-CE's
code on the sequences exactly as given (the agent's consecutive repeats dropped,
:func:`drop_repeats`), for sequences already sampled like VLN-CE's.

Positions are metres in the world frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal, get_args

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.geometry import polyline_length

DTW_SPACING = 0.25
"""Metres between resampled points of trajectory and reference before DTW ("steps"):
VLN-CE's forward step."""
NDTW_THRESHOLD = 3.0
"""nDTW's ``d_th``, metres: the field's success distance (VLN-CE, R2R), for every episode."""
NdtwPoints = Literal["steps", "as-given"]
NDTW_POINTS: tuple[str, ...] = get_args(NdtwPoints)
METRIC_CONVENTIONS: dict[str, Any] = {
    "success": "distance < radius",
    "ndtw_threshold_m": NDTW_THRESHOLD,
    "ndtw_points": f"steps of {DTW_SPACING} m",
}
"""How the per-episode metrics are computed (recorded with a run's config)."""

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

    ``|R|`` is the number of reference points and ``d_th`` metres (the field uses 3 m,
    :data:`NDTW_THRESHOLD`); identical sequences give 1. The value depends on how densely
    both sequences are sampled (see the module docstring).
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


def drop_repeats(points: Any) -> np.ndarray:
    """The (N, D) points without consecutive repeats (a robot standing or turning in
    place), as VLN-CE records an agent's positions; (K, D), K >= 1, order kept."""
    pts = _points(points, "points")
    keep = np.concatenate([[True], np.any(np.diff(pts, axis=0) != 0.0, axis=1)])
    return pts[keep]


def dtw_points(
    trajectory: Any, reference: Any, points: NdtwPoints = "steps", spacing: float = DTW_SPACING
) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) query and reference sequences that enter DTW (module docstring):
    ``"steps"``: both resampled every ``spacing`` metres; ``"as-given"``: the trajectory
    without consecutive repeats, the reference unchanged."""
    if points not in NDTW_POINTS:
        raise MetricError(f"unknown nDTW points {points!r}; choose from {NDTW_POINTS}")
    traj = _points(trajectory, "trajectory")[:, :2]
    ref = _points(reference, "reference_path")[:, :2]
    if points == "steps":
        return resample_polyline(traj, spacing), resample_polyline(ref, spacing)
    return drop_repeats(traj), ref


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
    *,
    ndtw_threshold: float = NDTW_THRESHOLD,
    ndtw_points: NdtwPoints = "steps",
    dtw_spacing: float = DTW_SPACING,
) -> dict[str, Any]:
    """All per-episode metrics as a JSON-ready dict.

    ``trajectory`` is the (N, 2|3) path travelled (start first, stop last), metres;
    ``reference_path`` the (M, 2|3) reference or None when the episode has none (then
    ``ndtw``, ``sdtw`` and ``dtw`` are None); ``shortest_length`` and ``navigation_error``
    are geodesic metres from the caller; ``ndtw_threshold`` is nDTW's ``d_th`` (metres);
    ``ndtw_points`` and ``dtw_spacing`` pick the points of DTW (:func:`dtw_points`).

    Keys: ``success``, ``oracle_success`` (bool), ``spl``, ``ne``, ``pl``, ``ndtw``,
    ``sdtw``, ``dtw`` (metres, on the points of DTW), ``shortest`` (metres).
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
        threshold = _length(ndtw_threshold, "ndtw_threshold")
        if threshold == 0.0:
            raise MetricError("ndtw_threshold must be > 0 metres (it is nDTW's d_th)")
        q, r = dtw_points(traj, reference_path, ndtw_points, dtw_spacing)
        cost = dtw(q, r)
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
