"""What the cameras have seen of the navigable map: view footprints and the explored map.

A view's *footprint* is the set of navmap cells its columns' free-space rays pass over
(:func:`navigator.mapping.projection.free_ranges`), each with a confidence that is highest at the
image centre and falls to 0 at its edges, ``cos^2(theta / (hfov / 2) * pi / 2)`` for a
column at ``theta`` from the optical axis (VLFM, Yokoyama et al. 2024). The explored map
is the union of all footprints so far; it drives frontiers (:mod:`navigator.mapping.frontiers`)
and the exploration memory of CLIP-Nav (prefer waypoints near unexplored navigable space).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from clipnav.navigator.mapping.projection import CameraModel, free_ranges, ray_cells, view_heading
from clipnav.navigator.scorers.base import ScorerError
from clipnav.sim.geometry import Pose2D
from scipy import ndimage

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


@dataclass(frozen=True)
class Footprint:
    """One view's footprint: flat cell indices ``row * W + col`` (C,) int64, unique, and
    their confidence (C,) float64 in [0, 1]."""

    cells: np.ndarray
    confidence: np.ndarray


def view_confidence(bearing: np.ndarray, hfov: float) -> np.ndarray:
    """``cos^2(theta / (hfov / 2) * pi / 2)``: 1 on the optical axis, 0 at the edges."""
    t = np.clip(np.abs(bearing) / (hfov / 2.0), 0.0, 1.0)
    return np.cos(t * math.pi / 2.0) ** 2


def footprint(
    depth: np.ndarray, pose: Pose2D, view: int, camera: CameraModel, navmap: NavMap, stride: int
) -> Footprint:
    """The cells one view's ``(H, W)`` depth image (metres) shows free, with confidence."""
    bearing, reach = free_ranges(depth, camera, stride)
    heading = view_heading(pose, view)
    pts, ray = ray_cells(pose.xy, heading + bearing, reach, navmap.resolution / 2.0)
    conf = view_confidence(bearing, camera.hfov)[ray]
    rc = navmap.world_to_cell(pts)
    h, w = navmap.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    flat = rc[inside, 0] * w + rc[inside, 1]
    conf = conf[inside]
    order = np.lexsort((-conf, flat))  # by cell, highest confidence first
    flat, conf = flat[order], conf[order]
    first = np.ones(len(flat), dtype=bool)
    first[1:] = flat[1:] != flat[:-1]
    return Footprint(cells=flat[first], confidence=conf[first])


def footprints(
    depth: np.ndarray | None, pose: Pose2D, camera: CameraModel, navmap: NavMap, stride: int
) -> list[Footprint]:
    """One :class:`Footprint` per view of ``depth`` (n_views, H, W) metres."""
    if depth is None:
        raise ScorerError("this navigator needs views.depth; render with RobotConfig(depth=True)")
    return [footprint(d, pose, v, camera, navmap, stride) for v, d in enumerate(depth)]


class ExploredMap:
    """The navmap cells seen so far (a bool grid shaped like the navmap)."""

    def __init__(self, navmap: NavMap) -> None:
        self.navmap = navmap
        self.seen = np.zeros(navmap.shape, dtype=bool)

    def update(self, prints: list[Footprint]) -> None:
        """Add the footprints' cells, closing the gaps between neighbouring rays."""
        new = np.zeros(self.navmap.shape[0] * self.navmap.shape[1], dtype=bool)
        for fp in prints:
            new[fp.cells] = True
        grid = new.reshape(self.navmap.shape)
        self.seen |= ndimage.binary_closing(grid, structure=np.ones((3, 3), bool), iterations=2)

    def unexplored_gain(self, radius: float) -> np.ndarray:
        """(H, W) float64: unexplored navigable area (square metres) in the square of
        half-width ``radius`` metres around each cell (a box sum over an integral image)."""
        res = self.navmap.resolution
        r = max(1, int(round(radius / res)))
        unknown = (self.navmap.navigable & ~self.seen).astype(np.float64)
        return box_sum(unknown, r) * res * res


def box_sum(grid: np.ndarray, r: int) -> np.ndarray:
    """(H, W): the sum of ``grid`` over the (2r+1) x (2r+1) window around each cell,
    cells outside the grid counting 0."""
    h, w = grid.shape
    padded = np.pad(grid, r + 1, constant_values=0.0)
    integral = padded.cumsum(axis=0).cumsum(axis=1)  # (H + 2r + 2, W + 2r + 2)
    k = 2 * r + 1
    return (
        integral[k : k + h, k : k + w]
        - integral[:h, k : k + w]
        - integral[k : k + h, :w]
        + integral[:h, :w]
    )
