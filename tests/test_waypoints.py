"""The waypoint rule's ways out: a robot blocked inside the clearance margin, and a start
in a narrow passage that bends within a metre (hand-made 0.1 m grids, robot radius 0)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.waypoints import SHORT_STEP, WaypointChooser
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NavMap, NavMapConfig
from clipnav.sim.types import Observation, Waypoint

from tests.test_policies import ScriptedScorer


def grid(occupied: np.ndarray) -> NavMap:
    return NavMap(occupied, np.zeros(2), NavMapConfig(resolution=0.1, robot_radius=0.0), "t")


def walled_corridor() -> NavMap:
    """2 x 10 m, the bottom row of cells (y < 0.1) occupied."""
    occ = np.zeros((20, 100), dtype=bool)
    occ[0] = True
    return grid(occ)


def bend() -> NavMap:
    """A 0.3 m wide strip up x in [0, 0.3] for 0.8 m, then a corridor along +x at
    y in [0.8, 1.0]: from the strip's foot nothing 1 m away is in line of sight."""
    occ = np.ones((10, 60), dtype=bool)
    occ[:8, :3] = False
    occ[8:, :] = False
    return grid(occ)


def test_a_robot_inside_the_margin_still_has_waypoints() -> None:
    nm = walled_corridor()
    pose = Pose2D(3.0, 0.05, 0.0)  # in the occupied row, as after a drive blocked by it
    assert not nm.is_free(pose.xy)
    chooser = WaypointChooser(nm)
    wp = chooser.best(pose, 0)
    assert wp is not None and wp[0] == pytest.approx(3.0 + 1.75, abs=0.15)
    assert nm.grid_line_of_sight(nm.nearest_free(pose.xy), wp)
    assert len(chooser.candidates(pose, 0)) > 0


def test_a_bend_within_a_metre_has_only_a_short_way_out() -> None:
    nm = bend()
    chooser = WaypointChooser(nm)
    pose = Pose2D(0.15, 0.05, math.pi / 2)  # at the strip's foot, facing up it
    assert all(chooser.best(pose, v) is None for v in range(4))
    found = chooser.way_out(pose, [2, 1, 0, 3])
    assert found is not None
    view, wp = found
    assert view == 0  # the back, left and right views face walls
    d = math.dist(pose.xy, wp)
    assert SHORT_STEP <= d < 1.0 and nm.grid_line_of_sight(pose.xy, wp)


def test_clip_nav_and_the_random_walk_take_the_short_way_out() -> None:
    nm = bend()
    pose = Pose2D(0.15, 0.05, math.pi / 2)
    obs = Observation(views=None, pose=pose)  # type: ignore[arg-type]  # scorer ignores views
    nav = ClipNav(ScriptedScorer([[[0.1, 0.0]] * 4]), ClipNavConfig())
    nav.reset("Go to the kitchen and clean the sink.", NavContext(nm, np.random.default_rng(0)))
    action, d = nav.act(obs)
    assert d.action == "waypoint" and isinstance(action, Waypoint)
    assert SHORT_STEP <= math.dist(pose.xy, (action.x, action.y)) < 1.0
    walk = RandomWalk(RandomWalkConfig(steps=3))
    walk.reset("", NavContext(nm, np.random.default_rng(0)))
    action, d = walk.act(obs)
    assert d.action == "waypoint" and SHORT_STEP <= math.dist(pose.xy, d.waypoint) < 1.0
