"""The one grid graph of navigable space, and the searches on it.

The navmap's navigable cells, 8-connected, as a symmetric scipy sparse matrix (node
``row * W + col``): an edge joins two navigable neighbours, a diagonal one only when both
cells it passes between are navigable too (no cutting through the corner where two
obstacle cells touch), and weighs its length in metres; with a wall penalty, times the mean
of its two cells' penalty (:func:`clearance_penalty`), so paths keep off walls.

Metrics measure on the plain graph (:meth:`sim.navmap.NavMap.shortest_path`,
:meth:`~sim.navmap.NavMap.distance_field`) and the robot plans on the penalised one
(``navigator/mapping/planning.py``): the same cells and edges, one engine
(:meth:`sim.navmap.NavMap.graph`). :func:`astar_path` is A* with the octile heuristic,
expanding a node's neighbours in a fixed order (:data:`NEIGHBOUR_ORDER`) so that among
paths of equal length it returns always the same one.
"""

from __future__ import annotations

import math
from heapq import heappop, heappush
from itertools import count

import numpy as np
from scipy.sparse import csr_matrix

NEIGHBOUR_ORDER: tuple[tuple[int, int], ...] = (
    (0, -1),
    (0, 1),
    (-1, 0),
    (1, 0),
    (-1, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
)
"""(d_row, d_col) of a node's neighbours in the order A* expands them."""
_RANK = {step: i for i, step in enumerate(NEIGHBOUR_ORDER)}


def grid_graph(
    navigable: np.ndarray, resolution: float, penalty: np.ndarray | None = None
) -> csr_matrix:
    """Symmetric (H*W, H*W) sparse graph of 8-connected ``navigable`` (H, W) cells; an
    edge weighs its length in metres (``resolution`` a side), times the mean of its two
    cells' ``penalty`` (H, W) >= 1 when given."""
    h, w = navigable.shape
    ids = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), w - max(0, dc)
        both = navigable[: h - dr, c0:c1] & navigable[dr:, c0 + dc : c1 + dc]
        if dr and dc:  # the side cells (r, c + dc) and (r + dr, c)
            both &= navigable[: h - dr, c0 + dc : c1 + dc] & navigable[dr:, c0:c1]
        a = ids[: h - dr, c0:c1][both]
        b = ids[dr:, c0 + dc : c1 + dc][both]
        wgt = np.full(len(a), resolution * math.hypot(dr, dc))
        if penalty is not None:
            flat = penalty.reshape(-1)
            wgt = wgt * 0.5 * (flat[a] + flat[b])
        rows += [a, b]
        cols += [b, a]
        weights += [wgt, wgt]
    return csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(h * w, h * w),
    )


def clearance_penalty(clearance: np.ndarray, robot_radius: float, margin: float) -> np.ndarray:
    """(H, W) >= 1: 1 where a cell has ``margin`` metres more clearance than the robot
    needs, rising linearly to 3 at the navigable edge, so paths keep to the middle of
    corridors and doorways and round corners widely enough to drive them straight."""
    spare = np.clip((clearance - robot_radius) / margin, 0.0, 1.0)
    return 1.0 + 2.0 * (1.0 - spare)


def astar_path(
    graph: csr_matrix, width: int, resolution: float, source: int, target: int
) -> list[int] | None:
    """The nodes of a shortest path from ``source`` to ``target`` on ``graph`` (a
    :func:`grid_graph` of a grid ``width`` cells wide, without penalty), both included;
    None when there is none. A* with the octile heuristic (exact on the 8-connected grid,
    so the path is a shortest one); ties go to the node queued first, neighbours queued in
    :data:`NEIGHBOUR_ORDER`."""
    indptr, indices, data = graph.indptr, graph.indices, graph.data
    tr, tc = divmod(target, width)
    diagonal = math.sqrt(2.0) - 1.0

    def octile(v: int) -> float:
        dr, dc = abs(v // width - tr), abs(v % width - tc)
        return resolution * (max(dr, dc) + diagonal * min(dr, dc))

    def neighbours(u: int) -> list[tuple[int, float]]:
        ur, uc = divmod(u, width)
        row = range(indptr[u], indptr[u + 1])
        out = [(int(indices[i]), float(data[i])) for i in row]
        return sorted(out, key=lambda e: _RANK[(e[0] // width - ur, e[0] % width - uc)])

    tie = count()
    queue: list[tuple[float, int, int, float, int | None]] = [(0, next(tie), source, 0, None)]
    queued: dict[int, tuple[float, float]] = {}  # node -> (cost from source, heuristic)
    parent: dict[int, int | None] = {}  # expanded node -> its parent
    while queue:
        _, _, node, dist, came_from = heappop(queue)
        if node == target:
            path = [node]
            step = came_from
            while step is not None:
                path.append(step)
                step = parent[step]
            return path[::-1]
        if node in parent and (parent[node] is None or queued[node][0] < dist):
            continue  # the source, or queued again before a cheaper path was found
        parent[node] = came_from
        for v, weight in neighbours(node):
            cost = dist + weight
            if v in queued:
                known, h = queued[v]
                if known <= cost:
                    continue
            else:
                h = octile(v)
            queued[v] = cost, h
            heappush(queue, (cost + h, next(tie), v, cost, node))
    return None
