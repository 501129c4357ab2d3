"""Pictures for people: the four camera views side by side, and a top-down map."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from sim.geometry import Pose2D
from sim.navmap import NavMap
from sim.robot import CAMERA_NAMES
from sim.scene import SceneMeta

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
