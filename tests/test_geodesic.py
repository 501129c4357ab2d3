"""The one grid graph (sim/geodesic.py): edges and weights by hand, the wall penalty, A*
against Dijkstra and against networkx's A* (the engine the metrics used before, whose
ties it keeps), and the navmap's graphs shared by metrics and the planner."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from clipnav.navigator.mapping.planning import Planner
from clipnav.sim.geodesic import NEIGHBOUR_ORDER, astar_path, clearance_penalty, grid_graph
from clipnav.sim.navmap import WALL_MARGIN, NavMap, NavMapConfig
from scipy.sparse.csgraph import dijkstra


def test_edges_and_weights_of_a_tiny_grid() -> None:
    # 2 x 3 cells, the top right one blocked: node = row * 3 + col
    navigable = np.array([[True, True, True], [True, True, False]])
    g = grid_graph(navigable, 0.5).toarray()
    d = 0.5 * math.sqrt(2.0)
    edges = {(0, 1): 0.5, (1, 2): 0.5, (3, 4): 0.5, (0, 3): 0.5, (1, 4): 0.5, (0, 4): d, (1, 3): d}
    expected = np.zeros((6, 6))
    for (a, b), w in edges.items():
        expected[a, b] = expected[b, a] = w
    np.testing.assert_array_equal(g, expected)  # (2, 4) would cut the blocked corner: no edge


def test_the_wall_penalty_scales_each_edge_by_its_cells_mean_penalty() -> None:
    navigable = np.ones((1, 3), dtype=bool)
    penalty = np.array([[1.0, 2.0, 3.0]])
    g = grid_graph(navigable, 0.1, penalty)
    assert g[0, 1] == pytest.approx(0.1 * 1.5) and g[1, 2] == pytest.approx(0.1 * 2.5)
    clearance = np.array([[0.2, 0.35, 0.5, 0.9]])  # robot radius 0.2, margin 0.3
    np.testing.assert_allclose(clearance_penalty(clearance, 0.2, 0.3), [[3.0, 2.0, 1.0, 1.0]])


def networkx_grid(navigable: np.ndarray, resolution: float) -> nx.Graph:
    """The grid graph as networkx held it before (edges added direction by direction, in
    row-major order): its A* is the reference for :func:`astar_path`'s ties."""
    h, w = navigable.shape
    ids = np.arange(h * w).reshape(h, w)
    graph = nx.Graph()
    graph.add_nodes_from(ids[navigable].tolist())
    coo = grid_graph(navigable, resolution).tocoo()
    edges = sorted(
        (
            (int(a), int(b), float(x))
            for a, b, x in zip(coo.row, coo.col, coo.data, strict=True)
            if a < b
        ),
        key=lambda e: (_direction(e[1] - e[0], w), e[0]),
    )
    graph.add_weighted_edges_from(edges)
    return graph


def _direction(offset: int, w: int) -> int:
    return [1, w, w + 1, w - 1].index(offset)


def test_astar_finds_shortest_paths_with_networkxs_ties() -> None:
    occupancy = np.zeros((12, 15), dtype=bool)
    occupancy[3:9, 6:8] = True
    nav = NavMap(occupancy, np.zeros(2), NavMapConfig(resolution=0.1, robot_radius=0.0), "p")
    g, w, res = nav.graph(), nav.shape[1], nav.resolution
    reference = networkx_grid(nav.navigable, res)
    nodes = np.flatnonzero(nav.navigable.reshape(-1))
    rng = np.random.default_rng(0)
    for source, target in rng.choice(nodes, size=(30, 2)):
        tr, tc = divmod(int(target), w)

        def octile(u: int, _: int, tr: int = tr, tc: int = tc) -> float:
            dr, dc = abs(u // w - tr), abs(u % w - tc)
            return res * (max(dr, dc) + (math.sqrt(2.0) - 1.0) * min(dr, dc))

        path = astar_path(g, w, res, int(source), int(target))
        assert path == nx.astar_path(reference, source, target, heuristic=octile)
        length = sum(g[a, b] for a, b in zip(path, path[1:], strict=False))
        assert length == pytest.approx(dijkstra(g, indices=int(source))[target], abs=1e-12)
    assert astar_path(g, w, res, 7, 7) == [7]
    assert len(NEIGHBOUR_ORDER) == 8


def test_no_path_between_separate_cells() -> None:
    navigable = np.array([[True, False, True]])
    assert astar_path(grid_graph(navigable, 0.1), 3, 0.1, 0, 2) is None


def test_metrics_and_the_planner_share_the_navmap_graph() -> None:
    occupancy = np.zeros((20, 30), dtype=bool)
    occupancy[5:15, 14:16] = True  # a pillar to walk around
    nav = NavMap(occupancy, np.zeros(2), NavMapConfig(resolution=0.1, robot_radius=0.2), "p")
    plain, walls = nav.graph(), nav.graph(wall_penalty=True)
    assert nav.graph() is plain and nav.graph(wall_penalty=True) is walls  # built once
    assert Planner(nav).graph is walls
    # the same edges; near the pillar the planner's edges cost up to 3 x their length
    np.testing.assert_array_equal(plain.indptr, walls.indptr)
    np.testing.assert_array_equal(plain.indices, walls.indices)
    ratio = walls.data / plain.data
    assert ratio.min() == pytest.approx(1.0) and 1.0 < ratio.max() <= 3.0
    penalty = clearance_penalty(nav.clearance, 0.2, WALL_MARGIN).reshape(-1)
    a, b = 0, 1  # the corner cell's first edge: far from the pillar, by the map's border
    assert walls[a, b] == pytest.approx(plain[a, b] * 0.5 * (penalty[a] + penalty[b]))
    # metric distances on the plain graph: the distance field is one Dijkstra on it
    goal = np.array([2.55, 1.05])
    r, c = nav.world_to_cell(goal)
    field = dijkstra(plain, indices=int(r) * nav.shape[1] + int(c)).reshape(nav.shape)
    np.testing.assert_array_equal(nav.distance_field(goal), field)
