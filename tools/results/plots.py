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
from clipnav.tools.results.durable import write_atomic, write_error
from clipnav.tools.results.floor_map import (
    FAILED_STOP_STYLE,
    GOAL_STYLE,
    START_STYLE,
    STOP_STYLE,
    add_legend,
    add_scale_bar,
    draw_floor,
    line_handle,
    map_axes,
    marker_handle,
    new_figure,
    set_title,
)
from clipnav.tools.results.summary import LABELS, OVERALL, Summary

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

BAR_METRICS: tuple[str, ...] = ("sr", "osr", "spl", "ndtw", "sdtw")
LEGEND_WIDTH = 2.6
"""Inches right of an evaluation map for its legend (episode ids at 7 pt)."""
MAX_LEGEND_EPISODES = 20
"""Trajectories named in a map's legend; one more entry counts the rest."""


class PlotError(ClipNavError, ValueError):
    """A plot input has the wrong shape or is empty."""


def _save(fig: Figure, path: Path) -> Path:
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(out.parent, exc) from None
    # no bbox_inches="tight": the pixel size stays fixed
    write_atomic(out, lambda f: fig.savefig(f, format="png"))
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
    fig = new_figure(figsize, dpi)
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
    counts = ", ".join(f"{n}: {s.count} ok / {s.errors} errors" for n, s in series)
    ax.set_title(f"Metrics per split ({counts})", fontsize=9)
    return _save(fig, path)


def _xy(value: Any, name: str, single: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if single:
        if arr.shape[-1:] not in ((2,), (3,)) or arr.ndim != 1:
            raise PlotError(f"{name} must be a (2,) or (3,) point, got shape {arr.shape}")
        return arr[:2]
    if arr.ndim != 2 or arr.shape[1] not in (2, 3) or len(arr) == 0:
        raise PlotError(f"{name} must be an (N, 2|3) array with N >= 1, got shape {arr.shape}")
    return arr[:, :2]


def plot_trajectories(
    occupancy: np.ndarray,
    origin_xy: Sequence[float],
    resolution: float,
    episodes: Sequence[Mapping[str, Any]],
    path: Path,
    title: str = "",
    *,
    rooms: Sequence[tuple[str, Any]] | None = None,
    figsize: tuple[float, float] = (10.0, 8.0),
    dpi: int = 100,
) -> Path:
    """:func:`trajectories_figure` written as PNG to ``path`` (``figsize * dpi`` pixels)."""
    fig = trajectories_figure(
        occupancy, origin_xy, resolution, episodes, title, rooms=rooms, figsize=figsize, dpi=dpi
    )
    return _save(fig, path)


def trajectories_figure(
    occupancy: np.ndarray,
    origin_xy: Sequence[float],
    resolution: float,
    episodes: Sequence[Mapping[str, Any]],
    title: str = "",
    *,
    rooms: Sequence[tuple[str, Any]] | None = None,
    figsize: tuple[float, float] = (10.0, 8.0),
    dpi: int = 100,
) -> Figure:
    """Top-down map: obstacles, and per episode its trajectory, start, stop, goal and
    reference path, each episode in its own colour and named in the legend.

    ``occupancy`` is (H, W) bool, True where a wall or obstacle is; cell ``[i, j]`` covers
    x in ``[ox + j * res, ox + (j + 1) * res)`` and y in ``[oy + i * res, ...)``, i.e.
    ``origin_xy`` is the world (x, y) of the lower-left corner of cell ``[0, 0]`` and rows
    grow with +y (metres). ``episodes`` items are mappings with ``trajectory`` (N, 2|3),
    ``start`` and ``goal`` (2|3,), ``reference_path`` ((M, 2|3) or None), ``success``
    (bool) and optionally ``id``. Each episode has its own colour (line and markers):
    trajectories are solid on success, dashed otherwise, and end in a square (success) or a
    cross (failure); reference paths are dotted.
    ``rooms`` are optional ``(name, polygon (K, 2))`` pairs drawn as outlines with a label.
    The legend sits outside the axes, right of the map.
    """
    occ = np.asarray(occupancy)
    if occ.ndim != 2 or occ.size == 0:
        raise PlotError(f"occupancy must be a non-empty (H, W) bool array, got shape {occ.shape}")
    if resolution <= 0:
        raise PlotError(f"resolution must be > 0 metres per cell, got {resolution}")
    polygons = [(name, _xy(poly, f"room {name!r} polygon")) for name, poly in rooms or ()]
    h, w = occ.shape
    ox, oy = float(origin_xy[0]), float(origin_xy[1])
    box = (ox, ox + w * resolution, oy, oy + h * resolution)
    fig, ax = map_axes(box, figsize[0], legend=LEGEND_WIDTH, height=figsize[1], dpi=dpi)
    extent = draw_floor(ax, occ, origin_xy, resolution, polygons)
    handles = _draw_episodes(ax, episodes)
    n_ok = sum(bool(ep["success"]) for ep in episodes)
    handles += [
        marker_handle("start", START_STYLE, "white"),
        marker_handle("stop (success)", STOP_STYLE, "white"),
        marker_handle("stop (failure)", FAILED_STOP_STYLE, "white"),
        marker_handle("goal point", GOAL_STYLE, "white"),
        line_handle("reference path", "grey", ls=":", lw=1.4),
    ]
    add_legend(ax, handles, fontsize=7)
    add_scale_bar(ax, extent[1] - extent[0])
    suffix = f"{len(episodes)} episodes, {n_ok} successful"
    set_title(ax, f"{title} ({suffix})" if title else suffix, fontsize=10)
    return fig


def _draw_episodes(ax: Axes, episodes: Sequence[Mapping[str, Any]]) -> list[Any]:
    """Draw every episode in its own colour; the legend entries of the first
    :data:`MAX_LEGEND_EPISODES` (and one saying how many more)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(episodes) <= 10 else "tab20"]
    handles: list[Any] = []
    for k, ep in enumerate(episodes):
        traj = _xy(ep["trajectory"], f"episodes[{k}].trajectory")
        start = _xy(ep["start"], f"episodes[{k}].start", single=True)
        goal = _xy(ep["goal"], f"episodes[{k}].goal", single=True)
        ok = bool(ep["success"])
        color = cmap(k % cmap.N)
        ref = ep.get("reference_path")
        if ref is not None:
            r = _xy(ref, f"episodes[{k}].reference_path")
            ax.plot(r[:, 0], r[:, 1], ls=":", lw=1.4, color=color, alpha=0.7)
        ls = "-" if ok else "--"
        ax.plot(traj[:, 0], traj[:, 1], ls=ls, lw=1.8, color=color, alpha=0.95)
        ax.plot(*start, color=color, **START_STYLE)
        ax.plot(*traj[-1], color=color, **(STOP_STYLE if ok else FAILED_STOP_STYLE))
        ax.plot(*goal, color=color, **GOAL_STYLE)
        if k < MAX_LEGEND_EPISODES:
            name = str(ep.get("id", f"episode {k}"))
            handles.append(line_handle(f"{name} ({'success' if ok else 'failure'})", color, ls))
    if len(episodes) > MAX_LEGEND_EPISODES:
        more = len(episodes) - MAX_LEGEND_EPISODES
        handles.append(line_handle(f"... and {more} more episodes", "white", lw=0.0))
    return handles
