"""Raw occupancy from the compiled geometry (sim/occupancy.py), before inflation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.errors import NavMapError
from clipnav.sim.occupancy import NavMapConfig, OccupancyGrid, occupancy_grid
from clipnav.sim.scene import load_scene

from tests.scenes import write_house


def cell(grid: OccupancyGrid, x: float, y: float) -> bool:
    c, r = np.floor((np.array([x, y]) - grid.origin) / grid.resolution).astype(int)
    return bool(grid.occupied[r, c])


def test_walls_and_objects_occupy_their_cells_and_floors_do_not(tmp_path: Path) -> None:
    model = load_scene(write_house(tmp_path / "house")).model
    grid = occupancy_grid(model, NavMapConfig())
    assert grid.resolution == 0.05
    assert cell(grid, 4.0, 0.5)  # the dividing wall (x 3.95-4.05)
    assert not cell(grid, 4.0, 2.0)  # its door opening
    assert cell(grid, 7.0, 2.0)  # the bed
    assert not cell(grid, 2.0, 1.0) and not cell(grid, 6.0, 3.5)  # open floor
    # not inflated: the cell next to the wall's face is free
    assert not cell(grid, 3.88, 0.5)


def test_same_model_same_grid_and_fingerprint(tmp_path: Path) -> None:
    model = load_scene(write_house(tmp_path / "house")).model
    a, b = occupancy_grid(model, NavMapConfig()), occupancy_grid(model, NavMapConfig())
    np.testing.assert_array_equal(a.occupied, b.occupied)
    assert a.fingerprint == b.fingerprint
    coarse = occupancy_grid(model, NavMapConfig(resolution=0.1))
    assert coarse.fingerprint != a.fingerprint and coarse.occupied.shape[0] < a.occupied.shape[0]


def test_grid_checks_its_shapes() -> None:
    with pytest.raises(NavMapError, match=r"occupied must be an \(H, W\) bool array"):
        OccupancyGrid(np.zeros((2, 2), dtype=np.int32), np.zeros(2), 0.05, "x")
    with pytest.raises(NavMapError, match=r"origin must be \(2,\) metres"):
        OccupancyGrid(np.zeros((2, 2), dtype=bool), np.zeros(3), 0.05, "x")
