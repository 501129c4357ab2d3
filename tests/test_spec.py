"""NavigatorSpec (navigator/spec.py): the results fingerprint and the recorded configs keep
the flat form they had before the continuous-space options were nested (so existing
results directories still resume), and what a spec needs is its policy class's answer."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from clipnav.navigator.base import Requirements
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.errors import ConfigError

OPTIONS = ContinuousConfig(
    backtrack_to_anchor=True,
    approach=True,
    approach_distance=0.7,
    memory=True,
    confirm_landmark=True,
    rank_ordinals=True,
    tie_margin=0.1,
    gain_radius=2.0,
)
SEQ = NavigatorSpec(
    navigator="seq-clip-nav", scorer="semantic", clipnav=ClipNavConfig(continuous=OPTIONS)
)
WAYPOINTS = {
    "min_distance": 1.0,
    "max_distance": 2.5,
    "preferred_distance": 1.75,
    "half_fov": math.pi / 4,
    "visited_radius": 0.6,
    "sample_spacing": 0.15,
}
CAMERA = {"height": 1.3, "hfov": math.pi / 2, "max_range": 5.0, "obstacle_height": 0.1}
# the fingerprint of SEQ as results directories hold it, keys in their order
FLAT = {
    "kgs_threshold": 0.6,
    "ac_threshold": 0.6,
    "max_steps": 20,
    "breakdown": "steps",
    "max_words": 6,
    "stop_after_last_keyphrase": True,
    "sequence": True,
    "sgs_window": 3,
    "sgs_threshold": 0.25,
    "backtrack_nodes": 2,
    "max_backtracks": 3,
    "backtrack_to_anchor": True,
    "approach": True,
    "approach_distance": 0.7,
    "memory": True,
    "confirm_landmark": True,
    "rank_ordinals": True,
    "tie_margin": 0.1,
    "gain_radius": 2.0,
    "waypoints": WAYPOINTS,
    "follow_hints": True,
    "camera": CAMERA,
}


def test_the_fingerprint_holds_the_options_flat_in_their_old_place() -> None:
    expected = {
        "navigator": "seq-clip-nav",
        "scorer": "semantic",
        "semantic_reference_share": 0.05,
        "clipnav": FLAT,
    }
    assert json.dumps(SEQ.to_json()) == json.dumps(expected)  # order too: the same bytes
    random = NavigatorSpec(navigator="random").to_json()
    assert random == {"navigator": "random", "random_steps": 8, "waypoints": WAYPOINTS}


def test_the_recorded_configs_are_flat_too() -> None:
    oracle = SemanticScorer({}, 1)
    config = ClipNav(oracle, SEQ.policy_config).config_dict()
    keys = ["navigator", "scorer", *FLAT]
    keys.insert(keys.index("max_steps"), "ac_thresholds")  # recorded even when empty
    assert list(config) == keys and config["ac_thresholds"] == ()
    assert json.dumps({k: config[k] for k in FLAT}) == json.dumps(FLAT)
    value_map = ValueMapNavigator(oracle, SEQ.policy_config).config_dict()
    assert value_map["policy"] == SEQ.policy_config.flat() and "continuous" not in value_map
    assert "continuous" not in ClipNavConfig().flat()


def test_per_object_thresholds_enter_the_fingerprint_only_when_set() -> None:
    plain = NavigatorSpec(navigator="clip-nav", scorer="semantic")
    assert "ac_thresholds" not in plain.to_json()["clipnav"]
    table = replace(plain, clipnav=ClipNavConfig(ac_thresholds=(("tv", 0.5),)))
    assert table.to_json()["clipnav"]["ac_thresholds"] == (("tv", 0.5),)


@pytest.mark.parametrize(
    ("spec", "needs"),
    [
        (NavigatorSpec(navigator="random", clip_threads=2), Requirements(False, False, 2)),
        (NavigatorSpec(navigator="clip-nav"), Requirements(False, False, 1)),
        (NavigatorSpec(navigator="clip-nav", scorer="semantic"), Requirements(False, True, 1)),
        (SEQ, Requirements(True, True, 1)),
        (NavigatorSpec(navigator="value-map", clip_threads=3), Requirements(True, False, 3)),
        (  # ordinals alone read depth: the spec asks the policy, which knows
            NavigatorSpec(
                navigator="clip-nav",
                clipnav=ClipNavConfig(continuous=ContinuousConfig(rank_ordinals=True)),
            ),
            Requirements(True, False, 1),
        ),
    ],
)
def test_the_spec_asks_the_policy_class_what_it_needs(
    spec: NavigatorSpec, needs: Requirements
) -> None:
    assert spec.requirements == needs


def test_continuous_options_are_checked_where_they_live() -> None:
    with pytest.raises(
        ConfigError,
        match=r"need approach_distance > 0, gain_radius > 0 \(metres\) and tie_margin >= 0, "
        r"got 0.0, 1.5, 0.05",
    ):
        ContinuousConfig(approach_distance=0.0)
    with pytest.raises(ConfigError, match="continuous must be a ContinuousConfig, got dict"):
        ClipNavConfig(continuous={"approach": True})  # type: ignore[arg-type]
