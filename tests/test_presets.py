"""Presets and the navigators' own defaults: what each turns on, and what wins."""

from __future__ import annotations

from dataclasses import replace

import pytest
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.presets import apply_preset
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.errors import ConfigError
from clipnav.tools.cli.commands import build_parser
from clipnav.tools.cli.navigator_args import navigator_spec

OPTIONS = ("approach", "memory", "confirm_landmark", "rank_ordinals", "backtrack_to_anchor")


def options(config: ClipNavConfig) -> tuple[bool, ...]:
    return tuple(getattr(config.continuous, k) for k in OPTIONS)


def test_the_paper_rules_are_the_default_of_clip_nav_and_seq() -> None:
    for nav in ("clip-nav", "seq-clip-nav"):
        policy = NavigatorSpec(navigator=nav, scorer="semantic").policy_config
        assert options(policy) == (False,) * 5 and policy.ac_threshold == 0.6
        assert not policy.continuous.verify
    assert ClipNav(SemanticScorer({}, 1)).policy.ac_threshold == 0.6


def test_the_continuous_preset_turns_on_the_options_that_measured_best() -> None:
    clip = NavigatorSpec(navigator="clip-nav", scorer="semantic", preset="continuous")
    assert options(clip.policy_config) == (True, True, True, True, False)
    assert clip.policy_config.ac_threshold == 0.1 and clip.requirements.depth
    seq = replace(clip, navigator="seq-clip-nav")
    assert options(seq.policy_config) == (True,) * 5 and seq.policy_config.sequence
    assert seq.to_json()["preset"] == "continuous"
    assert "preset" not in NavigatorSpec(navigator="clip-nav").to_json()  # old runs resume


def test_a_given_threshold_wins_over_the_presets() -> None:
    spec = NavigatorSpec(
        navigator="seq-clip-nav", preset="continuous", clipnav=ClipNavConfig(ac_threshold=0.3)
    )
    assert spec.policy_config.ac_threshold == 0.3
    assert apply_preset(ClipNavConfig(ac_threshold=0.991), "continuous").ac_threshold == 0.991


def test_the_preset_is_refused_for_the_value_map_and_unknown_names() -> None:
    with pytest.raises(ConfigError, match="--preset continuous is for clip-nav and seq-clip-nav"):
        NavigatorSpec(navigator="value-map", preset="continuous")
    with pytest.raises(ConfigError, match=r"unknown preset 'fast'; choose from \('paper', 'co"):
        NavigatorSpec(preset="fast")  # type: ignore[arg-type]


def test_the_value_map_defaults_are_its_best_measured_settings() -> None:
    spec = NavigatorSpec(navigator="value-map", scorer="semantic")
    assert spec.policy_config.ac_threshold == 0.1
    cfg = spec.valuemap
    assert (cfg.confirm, cfg.rooms.fuse_rooms, cfg.overshoot) == ("fused", False, 0.0)
    nav = ValueMapNavigator(SemanticScorer({}, 1), ClipNavConfig(), ValueMapConfig())
    assert nav.policy.ac_threshold == 0.1  # the same through the Python API
    assert spec.to_json()["clipnav"]["ac_threshold"] == 0.1


def test_the_preset_flag() -> None:
    parser = build_parser()
    base = ["eval", "--benchmark", "b", "--out", "o", "--scorer", "semantic"]
    spec = navigator_spec(
        parser.parse_args([*base, "--navigator", "seq-clip-nav", "--preset", "continuous"])
    )
    assert options(spec.policy_config) == (True,) * 5
    spec = navigator_spec(
        parser.parse_args(
            [*base, "--navigator", "clip-nav", "--preset", "continuous", "--ac-threshold", "0.2"]
        )
    )
    assert spec.policy_config.ac_threshold == 0.2
    vm = navigator_spec(parser.parse_args([*base, "--navigator", "value-map"]))
    assert vm.policy_config.ac_threshold == 0.1
