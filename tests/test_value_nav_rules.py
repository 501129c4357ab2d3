"""The value-map navigator's rules on a hand-made corridor: driving past a frontier, and
ordinal keyphrases counted at the instance of their rank."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.frontiers import beyond_frontier
from clipnav.navigator.mapping.instances import InstanceConfig, Instances
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NavMap, NavMapConfig

from tests.grids import corridor


def navigator(instruction: str, config: ValueMapConfig) -> ValueMapNavigator:
    nav = ValueMapNavigator(SemanticScorer({}, 1), ClipNavConfig(), config)
    nav.reset(instruction, NavContext(corridor(), np.random.default_rng(0)))
    return nav


@pytest.mark.parametrize(("overshoot", "x"), [(1.0, 5.95), (0.0, 4.95)])
def test_the_robot_drives_past_the_frontier_into_unseen_space(overshoot: float, x: float) -> None:
    nav = navigator("Go to the kitchen.", ValueMapConfig(step=10.0, overshoot=overshoot))
    nav.state.explored.seen[:, :50] = True  # seen up to x = 5 m: the frontier is column 49
    nav._planner.plan_from(np.array([1.0, 0.55]))
    data: dict[str, object] = {}
    wp = nav._frontier_waypoint(Pose2D(1.0, 0.55, 0.0), data)
    assert data["goal"] == pytest.approx([4.95, 0.45])  # the frontier's cell centre
    assert wp is not None and wp[0] == pytest.approx(x)


def test_an_ordinal_keyphrase_guides_away_from_instances_of_the_wrong_rank() -> None:
    nav = navigator(
        "Walk into the second bedroom, then make the bed.",
        ValueMapConfig(context_weight=0.0),
    )
    s = nav.state
    assert nav.keyphrases[0] == "walk into the second bedroom" and s.ordinals.of == {0: 2}
    s.values.value[s.values.index(nav.keyphrases[0])] = 1.0
    navmap = nav.episode.navmap
    start = navmap.cell_to_world(np.argwhere(np.ones((10, 100), bool)))[:, 0]
    inst = Instances(navmap, start.reshape(10, 100), InstanceConfig(merge_radius=1.0))
    s.ordinals.instances[0] = inst
    first = inst.add(np.array([[6.0, 0.5]]))
    guide = nav.guide()
    assert guide[5, 60] == 0.0 and guide[5, 20] == 1.0  # one bedroom seen: not the second
    second = inst.add(np.array([[2.0, 0.5]]))  # nearer the start: this one is the first
    assert (inst.rank(second), inst.rank(first)) == (1, 2)
    guide = nav.guide()
    assert guide[5, 60] == 1.0 and guide[5, 20] == 0.0  # back to the farther one


def test_without_ordinal_counting_no_instances_are_kept() -> None:
    nav = navigator(
        "Walk into the second bedroom, then make the bed.",
        ValueMapConfig(count_ordinals=False),
    )
    assert nav.state.ordinals.of == {}


def test_negative_overshoot_is_refused() -> None:
    with pytest.raises(ConfigError, match="overshoot must be >= 0"):
        ValueMapConfig(overshoot=-1.0)


def test_the_overshoot_never_aims_behind_a_wall() -> None:
    occupancy = np.zeros((20, 100), dtype=bool)
    occupancy[:15, 53] = True  # a wall 0.35 m past the frontier, open at its far end
    navmap = NavMap(occupancy, np.zeros(2), NavMapConfig(resolution=0.1, robot_radius=0.0), "w")
    config = ValueMapConfig(step=10.0, overshoot=1.0)
    nav = ValueMapNavigator(SemanticScorer({}, 1), ClipNavConfig(), config)
    nav.reset("Go to the kitchen.", NavContext(navmap, np.random.default_rng(0)))
    seen = nav.state.explored.seen
    seen[:, :50] = True
    nav._planner.plan_from(np.array([1.0, 0.55]))
    beyond = beyond_frontier(
        navmap, seen, nav._planner.distance, (5, 49), np.array([1.0, 0.55]), 1.0
    )
    assert beyond is not None and beyond[1] < 53  # on this side of the wall


def test_while_approaching_only_the_same_target_may_replace_it() -> None:
    nav = navigator("Go to the kitchen and open the fridge.", ValueMapConfig(retarget_radius=1.5))
    s, radius = nav.state, nav.config.retarget_radius
    assert s.may_retarget(np.array([[6.0, 0.5]]), radius)  # nothing approached yet
    s.target = np.array([[2.0, 0.4], [2.0, 0.6]])
    assert s.may_retarget(np.array([[3.0, 0.5], [3.4, 0.5]]), radius)  # 1.2 m: seen again
    assert not s.may_retarget(np.array([[6.0, 0.5]]), radius)  # another view's grounding


def test_confirm_ratio_must_be_a_fraction() -> None:
    with pytest.raises(ConfigError, match=r"confirm_ratio must be in \(0, 1\]"):
        ValueMapConfig(confirm_ratio=0.0)
    assert ValueMapConfig(confirm_ratio=1.0).confirm_ratio == 1.0


@pytest.mark.parametrize("confirmed", [True, False])
def test_on_arrival_an_unconfirmed_target_is_rejected_not_stopped_at(confirmed: bool) -> None:
    nav = navigator("Go to the kitchen and open the fridge.", ValueMapConfig())
    here = Pose2D(5.0, 0.5, 0.0)
    nav._planner.plan_from(here.xy)
    nav.state.target = np.array([[5.6, 0.5], [5.6, 0.6]])  # 0.6 m away: within reach
    # the activity's best score now: at its threshold, or below confirm_ratio x it
    ac = np.full(4, nav.ac_threshold if confirmed else 0.5 * nav.ac_threshold)
    data: dict[str, object] = {}
    out = nav._continue_approach(here, 3, ac, data)
    if confirmed:
        assert out is not None and out[1].stop_reason == "activity_grounded"
        assert out[1].step == 3
    else:  # the activity fell below confirm_ratio x its threshold up close: explore on
        assert out is None and nav.state.target is None and data["rejected_target"] is True
        assert nav.state.was_rejected(np.array([[5.6, 0.55]]))


def test_the_activity_stops_at_its_objects_threshold() -> None:
    policy = ClipNavConfig(ac_threshold=0.6, ac_thresholds=(("sink", 0.9),))
    nav = ValueMapNavigator(SemanticScorer({}, 1), policy, ValueMapConfig())
    for instruction, threshold in (
        ("Go to the kitchen and clean the sink.", 0.9),
        ("Go to the kitchen and open the fridge.", 0.6),
    ):
        nav.reset(instruction, NavContext(corridor(), np.random.default_rng(0)))
        assert nav.ac_threshold == threshold
