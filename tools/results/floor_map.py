"""What every top-down map draws the same way: the navigable map with axes in metres,
room outlines and names, a scale bar, start / stop / goal markers and a legend outside the
axes (so that it hides no room name).

Figures are matplotlib ``Figure`` s on an Agg canvas made here (no pyplot, no global
backend, nothing at import time); :func:`map_axes` lays a map out by hand, in inches, so
that the legend column beside it fits in a fixed pixel size (``figsize * dpi``). Used by
:mod:`tools.results.plots` (evaluation maps) and :mod:`tools.viz.figures` (render, demo
and value-map pictures).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.legend import Legend

_EDGE: dict[str, Any] = {"mec": "black", "mew": 0.8, "ls": "none"}
START_STYLE: dict[str, Any] = {"marker": "o", "ms": 8, **_EDGE}
STOP_STYLE: dict[str, Any] = {"marker": "s", "ms": 8, **_EDGE}
FAILED_STOP_STYLE: dict[str, Any] = {"marker": "X", "ms": 10, **_EDGE}
GOAL_STYLE: dict[str, Any] = {"marker": "*", "ms": 15, **_EDGE}
GOAL_COLOR = "#f2b705"
ROBOT_COLOR = "#e67800"
ROOM_TEXT: dict[str, Any] = {"ha": "center", "va": "center", "fontsize": 8, "color": "#333333"}
ROOM_BOX: dict[str, Any] = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8}


def new_figure(
    figsize: tuple[float, float],
    dpi: int = 100,
    layout: Literal["constrained"] | None = "constrained",
) -> Figure:
    """A Figure on its own Agg canvas, ``figsize * dpi`` pixels."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


MARGINS = {"left": 0.75, "right": 0.1, "bottom": 0.6, "top": 0.45}
"""Inches around a map's axes (tick labels, axis labels, title)."""


def map_axes(
    extent: Sequence[float],
    width: float,
    legend: float,
    height: float | None = None,
    dpi: int = 100,
) -> tuple[Figure, Axes]:
    """A figure ``width`` inches wide with one equal-aspect axes for a map of ``extent``
    (x0, x1, y0, y1 metres) and ``legend`` inches on its right for the legend. With
    ``height`` (inches) the map fits inside it; without, the height follows the map."""
    m = MARGINS
    map_w, map_h = extent[1] - extent[0], extent[3] - extent[2]
    axes_w = max(width - m["left"] - m["right"] - legend, 1.0)
    axes_h = axes_w * map_h / map_w
    if height is None:
        height = axes_h + m["bottom"] + m["top"]
    elif axes_h > height - m["bottom"] - m["top"]:
        axes_h = max(height - m["bottom"] - m["top"], 1.0)
        axes_w = axes_h * map_w / map_h
    fig = new_figure((width, height), dpi, layout=None)
    box = (m["left"] / width, m["bottom"] / height, axes_w / width, axes_h / height)
    return fig, fig.add_axes(box)


def figure_rgb(fig: Figure) -> np.ndarray:
    """(H, W, 3) uint8 pixels of ``fig`` drawn on its canvas."""
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
    return np.ascontiguousarray(rgba[..., :3])


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid of a (N, 2) polygon; vertex mean when the area is ~0."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return poly.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def draw_floor(
    ax: Axes,
    occupancy: np.ndarray,
    origin_xy: Sequence[float] | np.ndarray,
    resolution: float,
    rooms: Sequence[tuple[str, np.ndarray]] = (),
) -> tuple[float, float, float, float]:
    """Obstacles (grey) on free space (white), room outlines and names, axes in metres.

    ``occupancy``: (H, W) bool, True where the robot cannot be; row 0 is the lowest y and
    ``origin_xy`` the world (x, y) of cell [0, 0]'s lower-left corner (metres). ``rooms``:
    (name, (K, 2) polygon in metres). Returns the extent (x0, x1, y0, y1), metres.
    """
    h, w = occupancy.shape
    ox, oy = float(origin_xy[0]), float(origin_xy[1])
    extent = (ox, ox + w * resolution, oy, oy + h * resolution)
    ax.imshow(
        occupancy.astype(bool), cmap="Greys", vmin=0, vmax=1.6, origin="lower",
        extent=extent, interpolation="nearest",
    )  # fmt: skip
    for name, polygon in rooms:
        poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
        closed = np.vstack([poly, poly[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="#8a8a8a", lw=0.8, alpha=0.8)
        cx, cy = polygon_centroid(poly)
        ax.text(cx, cy, name, bbox=ROOM_BOX, zorder=4, **ROOM_TEXT)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return extent


def set_title(ax: Axes, title: str, fontsize: float = 9) -> None:
    """``title`` over ``ax``, wrapped to the axes' width (at most two lines)."""
    from matplotlib.figure import Figure

    fig = ax.get_figure()
    fig_width = fig.get_figwidth() if isinstance(fig, Figure) else 8.0
    width_in = ax.get_position().width * fig_width
    chars = max(int(width_in * 72 / (0.55 * fontsize)), 20)  # ~0.55 em per character
    lines = textwrap.wrap(title, chars, max_lines=2, placeholder=" ...")
    ax.set_title("\n".join(lines), fontsize=fontsize)


def scale_length(width: float) -> float:
    """A round length (1, 2 or 5 times a power of ten), at most a quarter of ``width``."""
    target = max(width / 4.0, 1e-6)
    power = 10.0 ** math.floor(math.log10(target))
    return max((m * power for m in (1.0, 2.0, 5.0) if m * power <= target), default=power)


def add_scale_bar(ax: Axes, width: float) -> Any:
    """A labelled scale bar (``"2 m"``) in the lower left of ``ax``; returns the artist."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = scale_length(width)
    bar = AnchoredSizeBar(
        ax.transData, length, f"{length:g} m", "lower left", pad=0.4, sep=3, color="black",
        frameon=True, size_vertical=width / 150.0,
    )  # fmt: skip
    bar.patch.set_alpha(0.8)
    ax.add_artist(bar)
    return bar


def add_legend(ax: Axes, handles: Sequence[Any], fontsize: float = 8, x: float = 1.02) -> Legend:
    """The legend of ``handles`` outside the axes, its left edge at ``x`` (axes fraction,
    right of the map), so that it hides nothing."""
    return ax.legend(
        handles=list(handles), loc="upper left", bbox_to_anchor=(x, 1.0),
        borderaxespad=0.0, fontsize=fontsize, framealpha=0.9,
    )  # fmt: skip


def marker_handle(label: str, style: dict[str, Any], color: str) -> Any:
    """A legend entry for a marker drawn with ``style`` and ``color``."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=color, label=label, **style)


def line_handle(label: str, color: Any, ls: str = "-", lw: float = 1.8) -> Any:
    """A legend entry for a line."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=color, ls=ls, lw=lw, label=label)
