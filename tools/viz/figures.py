"""Pictures for people: the four camera views side by side, a top-down map, and a
value-map episode."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from clipnav.navigator.base import NavigatorMaps
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NavMap
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.scene import SceneMeta
from PIL import Image, ImageDraw

LABEL_H = 18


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


def topdown_map(
    navmap: NavMap,
    meta: SceneMeta | None = None,
    pose: Pose2D | None = None,
    trajectory: np.ndarray | None = None,
    goal: tuple[float, float] | None = None,
    scale: int = 4,
) -> Image.Image:
    """Navigable space (light), obstacles (dark), room names, trajectory and robot pose."""
    occ = ~navmap.navigable  # (H, W) bool, True = not navigable; row 0 is the lowest y
    img = np.where(occ[..., None], np.uint8(70), np.uint8(225)).repeat(3, axis=2).astype(np.uint8)
    im = Image.fromarray(img[::-1]).resize(
        (occ.shape[1] * scale, occ.shape[0] * scale), Image.Resampling.NEAREST
    )
    draw = ImageDraw.Draw(im)

    def px(xy: Sequence[float] | np.ndarray) -> tuple[float, float]:
        c, r = (np.asarray(xy[:2], dtype=np.float64) - navmap.origin) / navmap.resolution
        return float(c) * scale, float(occ.shape[0] - r) * scale

    if meta is not None:
        for room in meta.rooms:
            cx, cy = px(room.centroid)
            x0, y0 = cx - 3 * len(room.name), cy - 6
            draw.rectangle(
                (x0 - 2, y0 - 1, x0 + 6 * len(room.name) + 2, y0 + 12), fill=(250, 250, 240)
            )
            draw.text((x0, y0), room.name, fill=(30, 50, 150))
    if trajectory is not None and len(trajectory) > 1:
        draw.line([px(p) for p in trajectory], fill=(220, 60, 30), width=2)
    if goal is not None:
        gx, gy = px(goal)
        draw.ellipse((gx - 5, gy - 5, gx + 5, gy + 5), outline=(20, 160, 40), width=2)
    if pose is not None:
        x, y = px((pose.x, pose.y))
        draw.ellipse((x - 5, y - 5, x + 5, y + 5), fill=(230, 120, 0))
        hx, hy = px((pose.x + 0.6 * math.cos(pose.yaw), pose.y + 0.6 * math.sin(pose.yaw)))
        draw.line([(x, y), (hx, hy)], fill=(230, 120, 0), width=3)
    return im


def compose(strip: Image.Image, top: Image.Image) -> Image.Image:
    """Views above, map below (scaled to the strip's width)."""
    ratio = strip.width / top.width
    top = top.resize((strip.width, max(1, int(top.height * ratio))), Image.Resampling.NEAREST)
    out = Image.new("RGB", (strip.width, strip.height + top.height + 4), (24, 24, 28))
    out.paste(strip, (0, 0))
    out.paste(top, (0, strip.height + 4))
    return out


def value_map_figure(
    navmap: NavMap,
    maps: NavigatorMaps,
    trajectory: np.ndarray,
    goal: tuple[float, float],
    path: Path,
    title: str = "",
) -> Path:
    """A value-map episode for people: the navmap, the value over explored cells
    (viridis), the frontiers with their utility, the trajectory (orange, start dot) and
    the goal (green star); written as PNG to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 7.0 * navmap.shape[0] / max(navmap.shape[1], 1) + 0.6))
    base = np.where(navmap.navigable, 0.93, np.where(navmap.occupancy, 0.25, 0.7))
    ax.imshow(base, origin="lower", extent=navmap.extent, cmap="gray", vmin=0, vmax=1)
    value = np.ma.masked_where(~maps.explored, maps.value)
    im = ax.imshow(value, origin="lower", extent=navmap.extent, cmap="viridis", vmin=0, vmax=1)
    fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="value")
    traj = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
    ax.plot(traj[:, 0], traj[:, 1], color=(0.9, 0.47, 0.0), lw=2.0, label="trajectory")
    ax.plot(traj[0, 0], traj[0, 1], "o", color=(0.9, 0.47, 0.0), ms=7)
    ax.plot(goal[0], goal[1], "*", color=(0.1, 0.8, 0.25), ms=16, mec="k", label="goal")
    if len(maps.frontiers):
        ax.scatter(maps.frontiers[:, 0], maps.frontiers[:, 1], c="cyan", edgecolors="k", s=40,
                   label="frontiers", zorder=3)  # fmt: skip
        for (x, y), u in zip(maps.frontiers, maps.utilities, strict=True):
            ax.annotate(f"{u:.2f}", (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path
