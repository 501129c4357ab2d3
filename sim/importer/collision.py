"""Collision boxes for a visual-only scan, derived from the same occupancy as navigation.

MuJoCo collides a mesh as its convex hull (a room would be a solid block), so scan meshes
are visual only and the robot is stopped by boxes instead:

1. ``sim.occupancy.occupancy_grid`` on the compiled visual-only scene (robot radius 0)
   gives the *obstacle* cells: any triangle in the robot's height band
   (``NavMapConfig.band``, 0.05-1.45 m above the floor);
2. the same code with the band :data:`FLOOR_BAND` around z = 0 gives the cells that have
   *floor* (closed by :data:`FLOOR_CLOSING` cells so scan speckle does not count as holes);
   cells without floor (outside the house, stairwells, holes) are *void*;
3. obstacle | void cells are merged into rectangles (runs of cells along a row, then runs
   with the same columns on consecutive rows), each one box from z = 0 to the band top.

The final scene's ``NavMap`` then sees these boxes (plus the visual triangles), so the
navigable space and the physics agree cell for cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from clipnav.sim.errors import NavMapError
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.occupancy import NavMapConfig, occupancy_grid
from scipy import ndimage

FLOOR_BAND = (-0.15, 0.05)
"""Heights (m) around the floor at z = 0 where a triangle counts as floor."""
FLOOR_CLOSING = 2
"""Binary closing iterations (cells) applied to the floor cells: fills holes <= ~2 cells."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned collision box: XY corners (metres) and height z in [0, top]."""

    x0: float
    y0: float
    x1: float
    y1: float
    top: float


@dataclass(frozen=True)
class CollisionGrid:
    """blocked: (H, W) bool obstacle | void; obstacle, void: (H, W) bool; origin (2,) m."""

    blocked: np.ndarray
    obstacle: np.ndarray
    void: np.ndarray
    origin: np.ndarray
    resolution: float


def collision_grid(model: mujoco.MjModel, config: NavMapConfig) -> CollisionGrid:
    """Obstacle and void cells of a compiled visual-only scene without a robot."""
    try:
        band = occupancy_grid(
            model,
            NavMapConfig(resolution=config.resolution, robot_radius=0.0, band=config.band),
            exclude_body=None,
        )
        floor = occupancy_grid(
            model,
            NavMapConfig(resolution=config.resolution, robot_radius=0.0, band=FLOOR_BAND),
            exclude_body=None,
        )
    except NavMapError as exc:
        raise ScanImportError(f"cannot map the scan's occupancy: {exc}") from exc
    if band.occupied.shape != floor.occupied.shape or not np.allclose(band.origin, floor.origin):
        raise ScanImportError("internal: obstacle and floor grids differ")  # same model, same grid
    has_floor = ndimage.binary_closing(
        floor.occupied, structure=np.ones((3, 3), dtype=bool), iterations=FLOOR_CLOSING
    )
    void = ~(has_floor | floor.occupied)
    return CollisionGrid(
        blocked=band.occupied | void,
        obstacle=band.occupied,
        void=void,
        origin=band.origin,
        resolution=config.resolution,
    )


def rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of an (H, W) mask with disjoint rectangles
    ``(row0, row1, col0, col1)`` (half-open): runs along each row, merged with the runs of
    the next rows that span exactly the same columns."""
    h = mask.shape[0]
    out: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    for r in range(h + 1):
        runs: set[tuple[int, int]] = set()
        if r < h:
            edges = np.flatnonzero(np.diff(np.concatenate([[0], mask[r].astype(np.int8), [0]])))
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for key in [k for k in open_runs if k not in runs]:
            out.append((open_runs.pop(key), r, key[0], key[1]))
        for key in runs:
            open_runs.setdefault(key, r)
    return sorted(out)


def boxes_of(grid: CollisionGrid, top: float) -> list[Box]:
    """One :class:`Box` per rectangle of ``grid.blocked``; edges lie on cell boundaries."""
    res, (ox, oy) = grid.resolution, grid.origin
    return [
        Box(
            x0=float(ox + c0 * res),
            y0=float(oy + r0 * res),
            x1=float(ox + c1 * res),
            y1=float(oy + r1 * res),
            top=top,
        )
        for r0, r1, c0, c1 in rectangles(grid.blocked)
    ]
