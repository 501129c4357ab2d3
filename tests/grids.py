"""Hand-made navmaps for tests of navigation rules."""

from __future__ import annotations

import numpy as np
from clipnav.sim.navmap import NavMap, NavMapConfig


def corridor(rows: int = 10, cols: int = 100) -> NavMap:
    """A free ``rows`` x ``cols`` grid of 0.1 m cells (1 x 10 m by default), origin (0, 0),
    robot radius 0."""
    return NavMap(
        np.zeros((rows, cols), dtype=bool),
        np.zeros(2),
        NavMapConfig(resolution=0.1, robot_radius=0.0),
        "corridor",
    )
