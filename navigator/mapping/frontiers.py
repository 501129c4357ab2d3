"""Frontiers: where seen navigable space meets unseen navigable space (Yamauchi, 1997).

The navigable map is known in advance (it stands for the navigation graph of discrete
VLN); what the robot has not yet *seen* with its cameras is unexplored. A frontier cell is
an explored navigable cell with an unexplored navigable 4-neighbour. Frontier cells are
grouped into 8-connected clusters; each cluster is represented by its cell nearest to the
cluster's centroid, the frontier waypoint. A frontier's *opening* is the number of
unexplored navigable cells in the unexplored 8-connected regions it touches: a doorway into
an unseen room opens much, a pocket behind a chair leg little.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from clipnav.sim.errors import ConfigError
from scipy import ndimage

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


@dataclass(frozen=True)
class Frontier:
    """One frontier cluster: its representative cell (row, col), its size and its
    opening (see the module docstring), both in cells."""

    cell: tuple[int, int]
    size: int
    opening: int = 0


def frontier_mask(explored: np.ndarray, navigable: np.ndarray) -> np.ndarray:
    """(H, W) bool: explored navigable cells with an unexplored navigable 4-neighbour."""
    if explored.shape != navigable.shape:
        raise ConfigError(
            f"explored {explored.shape} and navigable {navigable.shape} must have one shape"
        )
    unknown = np.pad(navigable & ~explored, 1, constant_values=False)
    touches = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return explored & navigable & touches


def frontier_clusters(
    explored: np.ndarray, navigable: np.ndarray, min_size: int = 1
) -> list[Frontier]:
    """The 8-connected clusters of :func:`frontier_mask` with at least ``min_size``
    cells, largest first (ties: by representative cell), each with the cell nearest to
    its centroid and its opening."""
    if min_size < 1:
        raise ConfigError(f"min_size must be >= 1 cell, got {min_size}")
    eight = np.ones((3, 3), dtype=bool)
    labels, count = ndimage.label(frontier_mask(explored, navigable), structure=eight)
    unknown, _ = ndimage.label(navigable & ~explored, structure=eight)
    region_size = np.bincount(unknown.ravel())
    region_size[0] = 0
    padded = np.pad(unknown, 1)
    out = []
    for k in range(1, count + 1):
        cells = np.argwhere(labels == k)
        if len(cells) < min_size:
            continue
        centroid = cells.mean(axis=0)
        rep = cells[int(np.argmin(np.sum((cells - centroid) ** 2, axis=1)))]
        r, c = cells[:, 0] + 1, cells[:, 1] + 1
        touched = np.unique(
            np.concatenate([padded[r - 1, c], padded[r + 1, c], padded[r, c - 1], padded[r, c + 1]])
        )
        opening = int(region_size[touched].sum())
        out.append(Frontier(cell=(int(rep[0]), int(rep[1])), size=len(cells), opening=opening))
    out.sort(key=lambda f: (-f.size, f.cell))
    return out


def beyond_frontier(
    navmap: NavMap,
    explored: np.ndarray,
    distance: np.ndarray,
    cell: tuple[int, int],
    here: np.ndarray,
    overshoot: float,
) -> tuple[int, int] | None:
    """The unexplored navigable cell within ``overshoot`` metres of frontier ``cell``, and
    reached through it (geodesic ``distance`` from the robot at most 1.5x the straight
    step past the frontier), that lies farthest along the line from the robot (``here``,
    metres) through the frontier; None when ``overshoot`` is 0 or no cell qualifies."""
    if overshoot <= 0:
        return None
    r = int(round(overshoot / navmap.resolution))
    h, w = navmap.shape
    r0, r1 = max(0, cell[0] - r), min(h, cell[0] + r + 1)
    c0, c1 = max(0, cell[1] - r), min(w, cell[1] + r + 1)
    rows, cols = np.mgrid[r0:r1, c0:c1]
    apart = np.hypot(rows - cell[0], cols - cell[1]) * navmap.resolution
    ok = (
        navmap.navigable[r0:r1, c0:c1]
        & ~explored[r0:r1, c0:c1]
        & (apart <= overshoot)
        # reached through the frontier, not around a wall
        & (distance[r0:r1, c0:c1] <= distance[cell] + 1.5 * apart + navmap.resolution)
    )
    if not ok.any():
        return None
    rc_here = (np.asarray(here, dtype=np.float64) - navmap.origin)[::-1] / navmap.resolution
    direction = np.asarray(cell, dtype=np.float64) - (rc_here - 0.5)
    along = (rows - cell[0]) * direction[0] + (cols - cell[1]) * direction[1]
    k = int(np.argmax(np.where(ok, along, -np.inf)))
    return (int(rows.flat[k]), int(cols.flat[k]))
