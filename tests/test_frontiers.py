"""Frontier extraction on hand-made grids."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.navigator.mapping.frontiers import Frontier, frontier_clusters, frontier_mask
from clipnav.sim.errors import ConfigError


def grid() -> tuple[np.ndarray, np.ndarray]:
    """5 x 8 navigable grid with a wall in column 4 except a door at row 2; columns 0-2
    explored, plus the door cell itself."""
    navigable = np.ones((5, 8), dtype=bool)
    navigable[:, 4] = False
    navigable[2, 4] = True
    explored = np.zeros((5, 8), dtype=bool)
    explored[:, :3] = True
    return explored, navigable


def test_frontier_mask_marks_seen_cells_next_to_unseen_navigable_ones() -> None:
    explored, navigable = grid()
    mask = frontier_mask(explored, navigable)
    expected = np.zeros((5, 8), dtype=bool)
    expected[:, 2] = True  # column 3 is navigable and unexplored
    np.testing.assert_array_equal(mask, expected)


def test_wall_cells_are_never_frontiers_nor_open_space() -> None:
    explored, navigable = grid()
    explored[:, 3] = True  # now only the door leads on
    mask = frontier_mask(explored, navigable)
    assert np.argwhere(mask).tolist() == [[2, 3]]


def test_clusters_have_centre_cell_size_and_opening() -> None:
    explored, navigable = grid()
    (f,) = frontier_clusters(explored, navigable)
    # unexplored navigable: column 3 (5 cells) + door (1) + columns 5-7 (15) = 21, one region
    assert f == Frontier(cell=(2, 2), size=5, opening=21)


def test_min_size_drops_small_clusters_and_order_is_largest_first() -> None:
    navigable = np.ones((6, 6), dtype=bool)
    explored = np.zeros((6, 6), dtype=bool)
    explored[:, :2] = True  # a 6-cell frontier on column 1
    explored[5, 4] = True  # a lone explored cell: a 1-cell frontier
    clusters = frontier_clusters(explored, navigable)
    assert [c.size for c in clusters] == [6, 1]
    assert [c.size for c in frontier_clusters(explored, navigable, min_size=2)] == [6]


def test_errors_name_the_bad_value() -> None:
    explored, navigable = grid()
    with pytest.raises(ConfigError, match="min_size must be >= 1 cell, got 0"):
        frontier_clusters(explored, navigable, min_size=0)
    with pytest.raises(ConfigError, match=r"explored \(5, 7\) and navigable \(5, 8\)"):
        frontier_mask(explored[:, :7], navigable)
