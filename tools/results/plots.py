"""PNG plots of a run: metric bars per split and top-down trajectory maps.

Figures are drawn on matplotlib's Agg canvas created inside each function (no pyplot, no
global backend switch, nothing at import time), at a fixed size: ``figsize * dpi`` pixels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.tools.results.summary import LABELS, OVERALL, Summary

if TYPE_CHECKING:
    from matplotlib.figure import Figure

BAR_METRICS: tuple[str, ...] = ("sr", "osr", "spl", "ndtw", "sdtw")
SUCCESS_COLOR = "#2a9d3f"
FAILURE_COLOR = "#d1342f"
REFERENCE_COLOR = "#2f6fd1"
GOAL_COLOR = "#f2b705"


class PlotError(ClipNavError, ValueError):
    """A plot input has the wrong shape or is empty."""


def _new_figure(figsize: tuple[float, float], dpi: int) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")  # no bbox_inches="tight": the pixel size stays fixed
    return out


def plot_metrics_per_split(
    summary: Summary,
    path: Path,
    *,
    figsize: tuple[float, float] = (8.0, 4.5),
    dpi: int = 100,
) -> Path:
    """Grouped bars of SR, OSR, SPL, nDTW, SDTW (percent): one group per metric, one bar
    per split (plus ``all`` when there are several splits). Returns ``path``."""
    series: list[tuple[str, Any]] = list(summary.splits.items())
    if len(series) != 1:
        series.append((OVERALL, summary.overall))
    if not series:
        raise PlotError("the summary has no splits to plot")
    fig = _new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(BAR_METRICS))
    width = 0.8 / len(series)
    for k, (name, stats) in enumerate(series):
        values = [stats.value(m) for m in BAR_METRICS]
        heights = [0.0 if v is None else 100.0 * v for v in values]
        bars = ax.bar(x + (k - (len(series) - 1) / 2) * width, heights, width, label=name)
        labels = ["n/a" if v is None else f"{100.0 * v:.1f}" for v in values]
        ax.bar_label(bars, labels=labels, fontsize=7, padding=1)
    ax.set_xticks(x, [LABELS[m] for m in BAR_METRICS])
    ax.set_ylabel("percent")
    ax.set_ylim(0.0, 105.0)
    ax.legend(title="split", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    counts = ", ".join(f"{n}: {s.count} ok / {s.failed} failed" for n, s in series)
    ax.set_title(f"Metrics per split ({counts})", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def _polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid of a (N, 2) polygon; vertex mean when the area is ~0."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return poly.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def _xy(value: Any, name: str, single: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if single:
        if arr.shape[-1:] not in ((2,), (3,)) or arr.ndim != 1:
            raise PlotError(f"{name} must be a (2,) or (3,) point, got shape {arr.shape}")
        return arr[:2]
    if arr.ndim != 2 or arr.shape[1] not in (2, 3) or len(arr) == 0:
        raise PlotError(f"{name} must be an (N, 2|3) array with N >= 1, got shape {arr.shape}")
    return arr[:, :2]


def _draw_rooms(ax: Any, rooms: Sequence[tuple[str, Any]]) -> None:
    """Each room's outline and its name at the centroid."""
    for name, polygon in rooms:
        poly = _xy(polygon, f"room {name!r} polygon")
        closed = np.vstack([poly, poly[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="#8a8a8a", lw=0.8, alpha=0.8)
        cx, cy = _polygon_centroid(poly)
        ax.text(cx, cy, name, ha="center", va="center", fontsize=8, color="#555555", alpha=0.9)


def _draw_episode(ax: Any, k: int, ep: Mapping[str, Any]) -> bool:
    """Episode ``k``'s reference, trajectory, start and goal; returns its success."""
    traj = _xy(ep["trajectory"], f"episodes[{k}].trajectory")
    start = _xy(ep["start"], f"episodes[{k}].start", single=True)
    goal = _xy(ep["goal"], f"episodes[{k}].goal", single=True)
    ok = bool(ep["success"])
    color = SUCCESS_COLOR if ok else FAILURE_COLOR
    ref = ep.get("reference_path")
    if ref is not None:
        r = _xy(ref, f"episodes[{k}].reference_path")
        ax.plot(r[:, 0], r[:, 1], ls="--", lw=1.2, color=REFERENCE_COLOR, alpha=0.8)
    ax.plot(traj[:, 0], traj[:, 1], lw=1.6, color=color, alpha=0.9)
    ax.plot(*start, marker="o", ms=7, color=color, mec="black", mew=0.8, ls="none")
    ax.plot(*goal, marker="*", ms=13, color=GOAL_COLOR, mec="black", mew=0.8, ls="none")
    return ok


def _legend_handles() -> list[Any]:
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], color=SUCCESS_COLOR, lw=1.6, label="trajectory (success)"),
        Line2D([], [], color=FAILURE_COLOR, lw=1.6, label="trajectory (failure)"),
        Line2D([], [], color=REFERENCE_COLOR, lw=1.2, ls="--", label="reference path"),
        Line2D([], [], marker="o", color="grey", mec="black", ls="none", label="start"),
        Line2D([], [], marker="*", ms=11, color=GOAL_COLOR, mec="black", ls="none", label="goal"),
    ]


def plot_trajectories(
    occupancy: np.ndarray,
    origin_xy: Sequence[float],
    resolution: float,
    episodes: Sequence[Mapping[str, Any]],
    path: Path,
    title: str = "",
    *,
    rooms: Sequence[tuple[str, Any]] | None = None,
    figsize: tuple[float, float] = (8.0, 8.0),
    dpi: int = 100,
) -> Path:
    """Top-down map: obstacles, and per episode its trajectory, start, goal and reference.

    ``occupancy`` is (H, W) bool, True where a wall or obstacle is; cell ``[i, j]`` covers
    x in ``[ox + j * res, ox + (j + 1) * res)`` and y in ``[oy + i * res, ...)``, i.e.
    ``origin_xy`` is the world (x, y) of the lower-left corner of cell ``[0, 0]`` and rows
    grow with +y (metres). ``episodes`` items are mappings with ``trajectory`` (N, 2|3),
    ``start`` and ``goal`` (2|3,), ``reference_path`` ((M, 2|3) or None) and ``success``
    (bool): trajectories are green on success, red otherwise; references are dashed blue.
    ``rooms`` are optional ``(name, polygon (K, 2))`` pairs drawn as outlines with a label.
    """
    occ = np.asarray(occupancy)
    if occ.ndim != 2 or occ.size == 0:
        raise PlotError(f"occupancy must be a non-empty (H, W) bool array, got shape {occ.shape}")
    if resolution <= 0:
        raise PlotError(f"resolution must be > 0 metres per cell, got {resolution}")
    ox, oy = float(origin_xy[0]), float(origin_xy[1])
    h, w = occ.shape
    extent = (ox, ox + w * resolution, oy, oy + h * resolution)
    fig = _new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(
        occ.astype(bool),
        cmap="Greys",
        vmin=0,
        vmax=1.6,  # obstacles dark grey, free space white
        origin="lower",
        extent=extent,
        interpolation="nearest",
    )
    _draw_rooms(ax, rooms or ())
    n_ok = sum(_draw_episode(ax, k, ep) for k, ep in enumerate(episodes))
    ax.legend(handles=_legend_handles(), loc="upper right", fontsize=7, framealpha=0.85)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    suffix = f"{len(episodes)} episodes, {n_ok} successful"
    ax.set_title(f"{title} ({suffix})" if title else suffix, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
