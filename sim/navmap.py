"""Navigable space from the compiled scene geometry: occupancy grid, geodesics, paths.

1. the occupancy grid comes from :func:`sim.occupancy.occupancy_grid` (the geoms of the
   compiled ``MjModel``, clipped to a height band and rasterised; see that module);
2. obstacles are inflated by ``robot_radius`` with a Euclidean distance transform;
3. the largest 8-connected free component is *navigable*; other free cells are
   *unreachable*.

Cell ``(row, col)`` covers ``[x0 + col*res, x0 + (col+1)*res) x [y0 + row*res, ...)``;
rows grow with +y, so plot with ``imshow(..., origin="lower", extent=navmap.extent)``.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import asdict
from pathlib import Path

import mujoco
import numpy as np
from clipnav.sim.errors import NavMapCacheError, NavMapError
from clipnav.sim.geodesic import astar_path, clearance_penalty, grid_graph
from clipnav.sim.geometry import polyline_length
from clipnav.sim.occupancy import (
    NAVMAP_FORMAT_VERSION,
    Bounds,
    NavMapConfig,
    model_fingerprint,
    occupancy_grid,
)
from numpy.typing import ArrayLike
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

NAVMAP_FILE = "navmap.npz"
"""The cached map in a scene directory (written by NavEnv and the scan importer)."""
WALL_MARGIN = 0.3
"""Metres of clearance beyond the robot radius below which the planner's path cost rises."""

__all__ = ["NAVMAP_FORMAT_VERSION", "Bounds", "NavMap", "NavMapConfig", "model_fingerprint"]


# ----------------------------------------------------------------------------- the map


class NavMap:
    """Occupancy grid, navigable cells and the grid graph over them (:mod:`sim.geodesic`).

    occupancy: (H, W) bool, cells touched by geometry in the height band (not inflated).
    clearance: (H, W) float metres, conservative distance from a cell centre to the
    nearest occupied cell's boundary (``edt * res - res / 2``, exact for axis-aligned
    faces on cell boundaries; negative inside obstacles).
    navigable: (H, W) bool, ``clearance > robot_radius`` and in the largest 8-connected
    component. unreachable: (H, W) bool, free but not connected to it.
    :meth:`graph`: the 8-connected grid graph, node ``row * W + col``, edges in metres
    (with ``wall_penalty``, longer near walls: what the robot plans on).
    """

    def __init__(
        self, occupancy: np.ndarray, origin: np.ndarray, config: NavMapConfig, fingerprint: str
    ) -> None:
        res = config.resolution
        self.config = config
        self.fingerprint = fingerprint
        self.resolution = res
        self.origin = np.asarray(origin, dtype=np.float64).reshape(2)
        self.occupancy = np.asarray(occupancy, dtype=bool)
        # The grid's border counts as occupied, so space outside the map never joins in.
        framed = np.pad(~self.occupancy, 1, constant_values=False)
        self.clearance = ndimage.distance_transform_edt(framed)[1:-1, 1:-1] * res - res / 2
        free = self.clearance > config.robot_radius
        labels, count = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
        if count == 0:
            raise NavMapError(
                f"no free space: every cell of the {self.shape[0]}x{self.shape[1]} map is "
                f"within robot_radius={config.robot_radius} m of geometry; check the height "
                f"band {config.band} and floor_height={config.floor_height}, or pass bounds"
            )
        sizes = np.bincount(labels.ravel())[1:]
        self.navigable = labels == int(np.argmax(sizes)) + 1
        self.unreachable = free & ~self.navigable
        _, self._nearest = ndimage.distance_transform_edt(~self.navigable, return_indices=True)
        self._graphs: dict[bool, csr_matrix] = {}

    # ---- construction and cache

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        config: NavMapConfig = NavMapConfig(),  # noqa: B008 - frozen, so safe to share
        *,
        exclude_body: str | None = "robot",
        bounds: Bounds | None = None,
    ) -> NavMap:
        """Occupancy of a compiled model at its ``qpos0``; see the module docstring.

        bounds: ((xmin, ymin), (xmax, ymax)) metres; default the XY extent of all
        non-robot geoms (and finite planes), padded by ``robot_radius + 2 * resolution``.
        """
        grid = occupancy_grid(model, config, exclude_body=exclude_body, bounds=bounds)
        return cls(grid.occupied, grid.origin, config, grid.fingerprint)

    def save(self, path: Path | str) -> None:
        """Write an ``.npz`` cache (occupancy, origin, config, fingerprint) beside ``path``,
        then renamed over it (a reader never sees half a cache)."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.writing")
        try:
            with open(tmp, "wb") as f:
                np.savez_compressed(
                    f,
                    format_version=np.int64(NAVMAP_FORMAT_VERSION),
                    occupancy=np.packbits(self.occupancy, axis=None),
                    shape=np.asarray(self.shape, np.int64),
                    origin=self.origin,
                    config=np.str_(json.dumps(asdict(self.config))),
                    fingerprint=np.str_(self.fingerprint),
                )
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)

    @classmethod
    def load(
        cls,
        path: Path | str,
        *,
        model: mujoco.MjModel | None = None,
        config: NavMapConfig | None = None,
        exclude_body: str | None = "robot",
    ) -> NavMap:
        """Read a cache written by :meth:`save`.

        With ``config`` the cached config must equal it; with ``model`` the cache is
        checked against :func:`model_fingerprint`. A stale cache raises
        :class:`NavMapError` (rebuild with :meth:`from_model`).
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as f:
                version = int(f["format_version"])
                shape = tuple(int(v) for v in f["shape"])
                occupancy = np.unpackbits(f["occupancy"], count=shape[0] * shape[1])
                origin = np.array(f["origin"], dtype=np.float64)
                cfg = json.loads(str(f["config"]))
                fingerprint = str(f["fingerprint"])
            cached = NavMapConfig(
                resolution=cfg["resolution"],
                robot_radius=cfg["robot_radius"],
                band=tuple(cfg["band"]),
                floor_height=cfg["floor_height"],
            )
        except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            raise NavMapCacheError(
                f"{path} is not a navmap cache ({type(exc).__name__}: {exc}); it is a cache: "
                "delete it and it is built again from the scene"
            ) from None
        if version != NAVMAP_FORMAT_VERSION:
            raise NavMapError(
                f"{path} is a stale navmap cache (format {version}, expected "
                f"{NAVMAP_FORMAT_VERSION}); rebuild it with NavMap.from_model"
            )
        if config is not None and config != cached:
            raise NavMapError(
                f"{path} is a stale navmap cache: built with {cached}, expected {config}; "
                "rebuild it with NavMap.from_model"
            )
        if model is not None:
            expected = model_fingerprint(model, cached, exclude_body)
            if expected != fingerprint:
                raise NavMapError(
                    f"{path} is a stale navmap cache: its fingerprint {fingerprint[:12]} does "
                    f"not match the model and config ({expected[:12]}); rebuild it with "
                    "NavMap.from_model"
                )
        return cls(occupancy.reshape(shape).astype(bool), origin, cached, fingerprint)

    # ---- grid geometry

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells; rows grow with +y, columns with +x."""
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))

    @property
    def bounds(self) -> Bounds:
        """((xmin, ymin), (xmax, ymax)) of the grid, metres."""
        h, w = self.shape
        x0, y0 = (float(v) for v in self.origin)
        return ((x0, y0), (x0 + w * self.resolution, y0 + h * self.resolution))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) for ``matplotlib.imshow(..., origin="lower")``."""
        (x0, y0), (x1, y1) = self.bounds
        return (x0, x1, y0, y1)

    @property
    def area_m2(self) -> float:
        """Navigable area: navigable cells times ``resolution**2``, square metres."""
        return float(self.navigable.sum()) * self.resolution**2

    def world_to_cell(self, xy: ArrayLike) -> np.ndarray:
        """(..., 2) metres -> (..., 2) int64 (row, col); not bounds-checked."""
        p = np.asarray(xy, dtype=np.float64)
        cr = np.floor((p - self.origin) / self.resolution).astype(np.int64)
        return cr[..., ::-1]

    def cell_to_world(self, cells: ArrayLike) -> np.ndarray:
        """(..., 2) (row, col) -> (..., 2) cell centres (x, y), metres."""
        rc = np.asarray(cells, dtype=np.float64)
        return self.origin + (rc[..., ::-1] + 0.5) * self.resolution

    def contains(self, xy: ArrayLike) -> bool:
        r, c = self.world_to_cell(self._xy(xy))
        return bool(0 <= r < self.shape[0] and 0 <= c < self.shape[1])

    def is_free(self, xy: ArrayLike) -> bool:
        """True when ``xy`` (metres) lies in a navigable cell."""
        p = self._xy(xy)
        if not self.contains(p):
            return False
        r, c = self.world_to_cell(p)
        return bool(self.navigable[r, c])

    def free_points(self) -> np.ndarray:
        """(M, 2) centres of all navigable cells, metres, row-major order."""
        return self.cell_to_world(np.argwhere(self.navigable))

    def nearest_free(self, xy: ArrayLike, max_distance: float | None = None) -> np.ndarray:
        """``xy`` itself if free, else the centre of the nearest navigable cell, (2,) metres.

        Raises :class:`NavMapError` when that is farther than ``max_distance`` metres.
        """
        p = self._xy(xy)
        if self.is_free(p):
            return p.copy()
        h, w = self.shape
        r, c = self.world_to_cell(p)
        r, c = min(max(int(r), 0), h - 1), min(max(int(c), 0), w - 1)
        best = self.cell_to_world(self._nearest[:, r, c])
        gap = float(np.linalg.norm(best - p))
        if max_distance is not None and gap > max_distance:
            raise NavMapError(
                f"nearest free point to {_fmt(p)} is {_fmt(best)}, {gap:.3f} m away "
                f"(> max_distance={max_distance} m)"
            )
        return best

    # ---- the grid graph and paths

    def graph(self, wall_penalty: bool = False) -> csr_matrix:
        """The (H*W, H*W) grid graph of the navigable cells (built once per option).

        Edges weigh their length in metres; with ``wall_penalty`` times the mean of their
        cells' :func:`~sim.geodesic.clearance_penalty` (``WALL_MARGIN`` metres beyond the
        robot radius): the planner's path cost. Metrics use the plain graph."""
        if wall_penalty not in self._graphs:
            penalty = None
            if wall_penalty:
                penalty = clearance_penalty(self.clearance, self.config.robot_radius, WALL_MARGIN)
            self._graphs[wall_penalty] = grid_graph(self.navigable, self.resolution, penalty)
        return self._graphs[wall_penalty]

    def grid_line_of_sight(self, a: ArrayLike, b: ArrayLike) -> bool:
        """True when the segment a-b (metres) stays in navigable cells (sampled every
        quarter cell). Symmetric: the samples are taken from the lexicographically
        smaller end, so a-b and b-a agree even for points on cell boundaries."""
        pa, pb = self._xy(a), self._xy(b)
        if (pb[0], pb[1]) < (pa[0], pa[1]):
            pa, pb = pb, pa
        n = int(math.ceil(np.linalg.norm(pb - pa) / (self.resolution / 4))) + 1
        pts = pa + np.linspace(0.0, 1.0, n)[:, None] * (pb - pa)
        rc = self.world_to_cell(pts)
        h, w = self.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        return bool(inside.all() and self.navigable[rc[:, 0], rc[:, 1]].all())

    def shortest_path(self, a: ArrayLike, b: ArrayLike, simplify: bool = True) -> np.ndarray:
        """(N, 2) metres from ``a`` to ``b`` (both included) through navigable cells.

        A* on the 8-connected graph, then (``simplify``) greedy string pulling: each
        vertex is joined to the farthest later one in :meth:`grid_line_of_sight`, so the
        path is a few straight segments. Raises :class:`NavMapError` for bad endpoints.
        """
        pa, pb = self._xy(a), self._xy(b)
        na, nb = self._node(pa, "start"), self._node(pb, "goal")
        w = self.shape[1]
        nodes = astar_path(self.graph(), w, self.resolution, na, nb)
        if nodes is None:  # the graph is one component; kept for clarity
            raise NavMapError(f"no path from {_fmt(pa)} to {_fmt(pb)}")
        cells = np.stack([np.asarray(nodes) // w, np.asarray(nodes) % w], axis=1)
        pts = np.concatenate([pa[None], self.cell_to_world(cells), pb[None]])
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.any(np.diff(pts, axis=0) != 0.0, axis=1)
        pts = pts[keep]
        if not simplify or len(pts) <= 2:
            return pts
        # Greedy string pulling only picks turning points among the grid path's cells;
        # alternating backward and forward passes over the resampled result let them
        # slide to the obstacle corners. Every pass can only shorten the path.
        path = self._pull(pts)
        for _ in range(4):
            candidate = self._pull(self._pull(self._resample(path)[::-1])[::-1])
            if polyline_length(candidate) >= polyline_length(path) - 1e-9:
                break
            path = candidate
        return path

    def _pull(self, pts: np.ndarray) -> np.ndarray:
        """Greedy string pulling: from each kept vertex jump to the last vertex of the
        run that stays in line of sight."""
        out, i = [pts[0]], 0
        while i < len(pts) - 1:
            j = i + 1
            while j + 1 < len(pts) and self.grid_line_of_sight(pts[i], pts[j + 1]):
                j += 1
            out.append(pts[j])
            i = j
        return np.array(out)

    def _resample(self, path: np.ndarray) -> np.ndarray:
        """The polyline with points every cell along each segment (ends kept exactly)."""
        out = [path[:1]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            n = max(1, int(math.ceil(np.linalg.norm(b - a) / self.resolution)))
            out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
        return np.concatenate(out)

    def geodesic(self, a: ArrayLike, b: ArrayLike) -> float:
        """Length in metres of the simplified :meth:`shortest_path` (>= Euclidean)."""
        return polyline_length(self.shortest_path(a, b, simplify=True))

    def distance_field(self, goal_xy: ArrayLike) -> np.ndarray:
        """(H, W) float64 geodesic metres from every navigable cell centre to the goal's
        cell (one single-source Dijkstra); inf off the navigable area.

        This is the 8-connected grid metric: exact along axes and diagonals, up to 8.2 %
        long in between (``(sqrt(2) - 1) * min + max`` vs. Euclidean); :meth:`geodesic`
        smooths the path and is the one to use for single pairs.
        """
        goal = self._node(self._xy(goal_xy), "goal")
        field = dijkstra(self.graph(), indices=goal)
        return np.asarray(field, dtype=np.float64).reshape(self.shape)

    # ---- helpers

    @staticmethod
    def _xy(xy: ArrayLike) -> np.ndarray:
        p = np.asarray(xy, dtype=np.float64)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise NavMapError(f"a point must be a finite (x, y) pair in metres, got {xy!r}")
        return p

    def _node(self, p: np.ndarray, role: str) -> int:
        """Graph node of a navigable point, else a :class:`NavMapError` that says why."""
        if self.is_free(p):
            r, c = self.world_to_cell(p)
            return int(r) * self.shape[1] + int(c)
        near = _fmt(self.nearest_free(p))
        (x0, y0), (x1, y1) = self.bounds
        where = f"map bounds x [{x0:.2f}, {x1:.2f}], y [{y0:.2f}, {y1:.2f}] m"
        if not self.contains(p):
            raise NavMapError(
                f"{role} {_fmt(p)} is outside the map ({where}); nearest free point: {near}"
            )
        r, c = self.world_to_cell(p)
        if self.unreachable[r, c]:
            raise NavMapError(
                f"{role} {_fmt(p)} is unreachable: its free space is not "
                f"connected to the navigable area ({where}); nearest "
                f"navigable point: {near}"
            )
        raise NavMapError(
            f"{role} {_fmt(p)} is inside an obstacle or within robot_radius="
            f"{self.config.robot_radius} m of one ({where}); nearest free point: {near}"
        )


def _fmt(p: np.ndarray) -> str:
    return f"({float(p[0]):.3f}, {float(p[1]):.3f})"
