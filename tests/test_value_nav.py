"""The value-map navigator with the semantic oracle on a generated apartment: it reaches
targets that CLIP-Nav (the paper's rules, same scorer) does not."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from clipnav.navigator.base import Requirements
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.runner import run_episode
from clipnav.tools.evaluation.success import SuccessChecker

ROBOT = RobotConfig(depth=True, segmentation=True)


def episode(
    eid: str, instruction: str, start: tuple[float, float, float], goal: dict[str, Any]
) -> Episode:
    x, y, yaw = start
    return Episode.from_json(
        {
            "id": eid,
            "scene": "apartment_A_0001",
            "split": "seen",
            "instruction": instruction,
            "start": {"x": x, "y": y, "yaw": yaw},
            "goal": {"radius": 1.5, **goal},
            "reference_path": [[x, y], goal["point"]],
            "shortest_path_length": 7.5,
        }
    )


# Two episodes of the benchmark's first seen apartment (style A, seed 1): targets in the
# first bedroom, out of sight from the start.
EPISODES = [
    episode(
        "apartment_A_0001_004",
        "Head to the first bedroom, then fold the blanket beside the bed.",
        (1.525, 2.275, 2.135538579126397),
        {"object_id": "obj_6", "category": "blanket", "room_id": "room_0",
         "position": [1.885, 8.57, 0.455], "size": [1.51, 1.3, 0.31], "yaw": -3.141593,
         "point": [4.125, 9.025]},
    ),
    episode(
        "apartment_A_0001_008",
        "Enter the first bedroom and then open the wardrobe.",
        (4.025, 3.275, 2.270011154909999),
        {"object_id": "obj_3", "category": "wardrobe", "room_id": "room_0",
         "position": [1.49, 6.875, 1.025], "size": [1.68, 0.63, 2.05], "yaw": 0.0,
         "point": [3.275, 8.275]},
    ),
]  # fmt: skip


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    d: Path = tmp_path_factory.mktemp("apt1") / "apartment_A_0001"
    meta = generate_apartment(ApartmentConfig(seed=1, style="A"), d)
    assert {o.id: o.category for o in meta.objects}.get("obj_6") == "blanket"
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        yield e


def test_value_map_succeeds_where_clip_nav_fails(env: NavEnv) -> None:
    checker = SuccessChecker(env.scene, env.data)
    scorer = SemanticScorer.from_scene(env.scene)
    for ep in EPISODES:
        clip_nav = run_episode(env, ClipNav(scorer), ep, checker, seed=1)
        value_map = run_episode(env, ValueMapNavigator(scorer), ep, checker, seed=1)
        assert not clip_nav.metrics["success"], ep.id
        assert value_map.metrics["success"], (ep.id, value_map.stop_reason)
        assert value_map.stop_reason == "activity_grounded"
        assert value_map.metrics["spl"] > 0.3


def test_spec_builds_it_with_depth() -> None:
    spec = NavigatorSpec(navigator="value-map", scorer="semantic")
    assert spec.requirements == Requirements(depth=True, segmentation=True, threads=1)
    assert "valuemap" in spec.to_json()
    assert "valuemap" not in NavigatorSpec(navigator="clip-nav").to_json()
    assert not NavigatorSpec(navigator="clip-nav").requirements.depth
    memory = ClipNavConfig(continuous=ContinuousConfig(memory=True))
    assert NavigatorSpec(navigator="seq-clip-nav", clipnav=memory).requirements.depth


def test_config_errors_name_the_value() -> None:
    with pytest.raises(ConfigError, match="context_gate must be in \\[0, 1\\], got 1.5"):
        ValueMapConfig(context_gate=1.5)
    with pytest.raises(ConfigError, match="step must be > 0, got 0.0"):
        ValueMapConfig(step=0.0)
    with pytest.raises(ConfigError, match="distance_weight must be >= 0, got -1.0"):
        ValueMapConfig(distance_weight=-1.0)
