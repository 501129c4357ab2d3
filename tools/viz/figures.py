"""Pictures for people: the four camera views side by side, a top-down map in metres
(axes, scale bar, legend: :mod:`tools.results.floor_map`), and a value-map episode."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.navigator.base import NavigatorMaps
from clipnav.sim.geometry import Pose2D, wrap_angle
from clipnav.sim.navmap import NavMap
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.scene import SceneMeta
from clipnav.tools.results.floor_map import (
    GOAL_COLOR,
    GOAL_STYLE,
    ROBOT_COLOR,
    START_STYLE,
    STOP_STYLE,
    add_legend,
    add_scale_bar,
    draw_floor,
    figure_rgb,
    line_handle,
    map_axes,
    marker_handle,
    set_title,
)
from PIL import Image, ImageDraw

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

LABEL_H = 18
TRAJECTORY_COLOR = "#d1342f"
LEGEND_WIDTH = 2.3
"""Inches right of a map for its legend."""
COLORBAR_WIDTH = 1.0
"""Inches right of the value map for its colour bar and its labels."""
FRONTIER_STYLE: dict[str, Any] = {"marker": "o", "ms": 7, "mec": "black", "ls": "none"}


def views_strip(
    rgb: np.ndarray, labels: Sequence[str] = CAMERA_NAMES, scores: Sequence[float] | None = None
) -> Image.Image:
    """(4, H, W, 3) uint8 views -> one labelled image, left to right in camera order."""
    n, h, w, _ = rgb.shape
    strip = Image.new("RGB", (n * w + (n - 1) * 4, h + LABEL_H), (24, 24, 28))
    draw = ImageDraw.Draw(strip)
    for i in range(n):
        x = i * (w + 4)
        strip.paste(Image.fromarray(rgb[i]), (x, LABEL_H))
        text = labels[i] if scores is None else f"{labels[i]}  {scores[i]:.2f}"
        draw.text((x + 4, 3), text, fill=(235, 235, 235))
    return strip


def map_figure(
    navmap: NavMap,
    meta: SceneMeta | None = None,
    *,
    pose: Pose2D | None = None,
    pose_label: str = "robot",
    trajectory: np.ndarray | None = None,
    start: Pose2D | None = None,
    goal: tuple[float, float] | None = None,
    title: str = "",
    width_px: int = 908,
    dpi: int = 100,
) -> Figure:
    """A top-down map in metres: obstacles, room names, a scale bar and, when given, the
    trajectory ((K, 2) metres), its start, the goal point and the robot's pose with its
    heading (``pose_label``: "robot" at a rendered pose, "stop" at an episode's end); every
    marker is in the legend, outside the map. ``width_px`` wide (908: the strip of four
    224-pixel views)."""
    x0, x1, y0, y1 = navmap.extent
    fig, ax = map_axes(navmap.extent, width_px / dpi, legend=LEGEND_WIDTH, dpi=dpi)
    rooms = [(r.name, r.polygon_array) for r in meta.rooms] if meta is not None else []
    draw_floor(ax, ~navmap.navigable, navmap.origin, navmap.resolution, rooms)
    handles: list[Any] = []
    if trajectory is not None and len(trajectory) > 1:
        traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
        ax.plot(traj[:, 0], traj[:, 1], color=TRAJECTORY_COLOR, lw=2.0, zorder=5)
        handles.append(line_handle("trajectory", TRAJECTORY_COLOR))
    if start is not None:
        ax.plot(start.x, start.y, color=TRAJECTORY_COLOR, zorder=6, **START_STYLE)
        handles.append(marker_handle(f"start\n{_pose_text(start)}", START_STYLE, TRAJECTORY_COLOR))
    if goal is not None:
        ax.plot(goal[0], goal[1], color=GOAL_COLOR, zorder=6, **GOAL_STYLE)
        label = f"goal point\n({goal[0]:.2f}, {goal[1]:.2f})"
        handles.append(marker_handle(label, GOAL_STYLE, GOAL_COLOR))
    if pose is not None:
        handles.append(_draw_pose(ax, pose, pose_label))
    if handles:
        add_legend(ax, handles)
    add_scale_bar(ax, x1 - x0)
    if title:
        set_title(ax, title)
    return fig


def _draw_pose(ax: Axes, pose: Pose2D, label: str) -> Any:
    """The robot at ``pose`` with an arrow along its heading; returns its legend entry."""
    style = STOP_STYLE if label == "stop" else START_STYLE
    ax.plot(pose.x, pose.y, color=ROBOT_COLOR, zorder=7, **style)
    ax.annotate(
        "", xy=(pose.x + 0.7 * math.cos(pose.yaw), pose.y + 0.7 * math.sin(pose.yaw)),
        xytext=(pose.x, pose.y), zorder=7,
        arrowprops={"arrowstyle": "-|>", "color": ROBOT_COLOR, "lw": 2.0},
    )  # fmt: skip
    return marker_handle(f"{label}, arrow: heading\n{_pose_text(pose)}", style, ROBOT_COLOR)


def _pose_text(pose: Pose2D) -> str:
    return f"({pose.x:.2f}, {pose.y:.2f}), yaw {math.degrees(wrap_angle(pose.yaw)):.0f} deg"


def topdown_map(navmap: NavMap, meta: SceneMeta | None = None, **kw: Any) -> Image.Image:
    """:func:`map_figure` (same keywords) as an RGB image."""
    return Image.fromarray(figure_rgb(map_figure(navmap, meta, **kw)))


def compose(strip: Image.Image, top: Image.Image) -> Image.Image:
    """Views above, map below, neither scaled: the narrower one is centred."""
    width = max(strip.width, top.width)
    out = Image.new("RGB", (width, strip.height + top.height + 4), (24, 24, 28))
    out.paste(strip, ((width - strip.width) // 2, 0))
    out.paste(top, ((width - top.width) // 2, strip.height + 4))
    return out


def value_map_figure(
    navmap: NavMap,
    maps: NavigatorMaps,
    trajectory: np.ndarray,
    goal: tuple[float, float],
    path: Path,
    title: str = "",
) -> Path:
    """:func:`value_map_plot` written as PNG to ``path``."""
    fig = value_map_plot(navmap, maps, trajectory, goal, title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path


def value_map_plot(
    navmap: NavMap,
    maps: NavigatorMaps,
    trajectory: np.ndarray,
    goal: tuple[float, float],
    title: str = "",
) -> Figure:
    """A value-map episode for people: the navmap, the value over explored cells
    (viridis), the frontiers with their utility, the trajectory ((K, 2) metres) with its
    start and stop, and the goal point; axes in metres, a scale bar, the legend outside
    the map."""
    x0, x1, y0, y1 = navmap.extent
    fig, ax = map_axes(navmap.extent, 10.0, legend=LEGEND_WIDTH + COLORBAR_WIDTH)
    base = np.where(navmap.navigable, 0.93, np.where(navmap.occupancy, 0.25, 0.7))
    ax.imshow(base, origin="lower", extent=navmap.extent, cmap="gray", vmin=0, vmax=1)
    value = np.ma.masked_where(~maps.explored, maps.value)
    im = ax.imshow(value, origin="lower", extent=navmap.extent, cmap="viridis", vmin=0, vmax=1)
    pos = ax.get_position()
    inch = 1.0 / fig.get_figwidth()  # figure fraction per inch
    cax = fig.add_axes((pos.x1 + 0.15 * inch, pos.y0, 0.18 * inch, pos.height))
    fig.colorbar(im, cax=cax, label="value (explored cells)")
    traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
    ax.plot(traj[:, 0], traj[:, 1], color=TRAJECTORY_COLOR, lw=2.0)
    ax.plot(traj[0, 0], traj[0, 1], color=TRAJECTORY_COLOR, **START_STYLE)
    ax.plot(traj[-1, 0], traj[-1, 1], color=TRAJECTORY_COLOR, **STOP_STYLE)
    ax.plot(goal[0], goal[1], color=GOAL_COLOR, **GOAL_STYLE)
    handles = [
        line_handle("trajectory", TRAJECTORY_COLOR),
        marker_handle("start", START_STYLE, TRAJECTORY_COLOR),
        marker_handle("stop", STOP_STYLE, TRAJECTORY_COLOR),
        marker_handle("goal point", GOAL_STYLE, GOAL_COLOR),
    ]
    if len(maps.frontiers):
        ax.scatter(maps.frontiers[:, 0], maps.frontiers[:, 1], c="cyan", edgecolors="k", s=40,
                   zorder=3)  # fmt: skip
        for (x, y), u in zip(maps.frontiers, maps.utilities, strict=True):
            ax.annotate(f"{u:.2f}", (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
        handles.append(marker_handle("frontier (its utility)", FRONTIER_STYLE, "cyan"))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    set_title(ax, title)
    add_legend(ax, handles, x=1.0 + COLORBAR_WIDTH * inch / pos.width)
    add_scale_bar(ax, x1 - x0)
    return fig
