"""Geodesic distances on the navmap from the robot, and waypoints along the path to a goal.

The navmap's grid graph with its wall penalty (:meth:`sim.navmap.NavMap.graph`, the one
the metrics measure on, penalised near walls: :mod:`sim.geodesic`): one Dijkstra from the
robot's cell gives the path cost to every cell and the predecessors from which the path to
any chosen cell is read. A waypoint is the farthest cell of that path that is in
straight line of sight and at most ``max_step`` metres away, so the controller can drive
it in one straight segment.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse.csgraph import dijkstra

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


class Planner:
    """Distances and straight-line waypoints on one navmap; :meth:`plan_from` per decision.

    Distances are path costs: metres, weighted up near obstacles
    (:func:`~sim.geodesic.clearance_penalty` with a ``WALL_MARGIN`` of 0.3 m)."""

    def __init__(self, navmap: NavMap) -> None:
        self.navmap = navmap
        self.graph = navmap.graph(wall_penalty=True)
        self.distance = np.full(navmap.shape, np.inf)
        self._pred = np.full(navmap.shape[0] * navmap.shape[1], -9999, dtype=np.int64)
        self._origin = np.zeros(2)

    def plan_from(self, xy: np.ndarray) -> np.ndarray:
        """Dijkstra from the navigable cell nearest ``xy`` (metres); returns and keeps
        (H, W) geodesic metres, inf where unreachable."""
        start_xy = self.navmap.nearest_free(np.asarray(xy, dtype=np.float64))
        r, c = self.navmap.world_to_cell(start_xy)
        # lines of sight start from the cell centre: a robot on a cell's edge would
        # otherwise graze the non-navigable neighbour with every segment
        self._origin = self.navmap.cell_to_world(np.array([r, c]))
        start = int(r) * self.navmap.shape[1] + int(c)
        dist, pred = dijkstra(self.graph, indices=start, return_predecessors=True)
        self.distance = dist.reshape(self.navmap.shape)
        self._pred = pred
        return self.distance

    def path_to(self, cell: tuple[int, int]) -> np.ndarray:
        """(N, 2) cell centres (metres) from the planning start to ``cell``; empty when
        unreachable."""
        w = self.navmap.shape[1]
        node = cell[0] * w + cell[1]
        if not np.isfinite(self.distance[cell]):
            return np.zeros((0, 2))
        nodes = [node]
        while self._pred[nodes[-1]] >= 0:
            nodes.append(int(self._pred[nodes[-1]]))
        nodes.reverse()
        arr = np.asarray(nodes)
        return self.navmap.cell_to_world(np.stack([arr // w, arr % w], axis=1))

    def waypoint_to(
        self, cell: tuple[int, int], max_step: float, min_step: float = 0.05
    ) -> tuple[float, float] | None:
        """The farthest cell of the path to ``cell`` that is in line of sight of the
        planning start and within ``max_step`` metres of it (the goal itself when it is
        that close); None when unreachable or when that point is nearer than ``min_step``
        metres and is not the goal (the path cannot be driven straight from here)."""
        path = self.path_to(cell)
        if len(path) < 2:
            return None
        here = self._origin
        near = np.linalg.norm(path - here, axis=1) <= max_step
        best = None
        for i in np.flatnonzero(near)[::-1]:  # farthest first
            if self.navmap.grid_line_of_sight(here, path[i]):
                best = int(i)
                break
        if best is None:
            return None
        p = path[best]
        if np.linalg.norm(p - here) < min_step and best != len(path) - 1:
            return None
        if np.linalg.norm(p - here) < 0.05:
            return None
        return (float(p[0]), float(p[1]))
