"""What CLIP-Nav does with the breakdown's navigator hints (navigator/policies/clip_nav.py)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.instructions import NavHint
from clipnav.navigator.policies.clip_nav import ClipNav, preferred_view
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import CAMERA_NAMES, RobotConfig
from clipnav.sim.scene import load_scene
from clipnav.sim.types import Waypoint

from tests.scenes import write_house
from tests.test_policies import ScriptedScorer

ROBOT = RobotConfig(width=64, height=64)
TURN_THEN_BEDROOM = "Turn left and walk into the bedroom. Stop near the bed."


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    d = write_house(tmp_path_factory.mktemp("house") / "house")
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        yield e


def hint(kind: str, value: str, at: int) -> NavHint:
    return NavHint(kind, value, at, f"{kind} {value}")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("hints", "k", "view"),
    [
        ((hint("turn", "left", 0),), 0, "left"),
        ((hint("turn", "right", 1),), 1, "right"),
        ((hint("turn", "around", 0),), 0, "back"),
        ((hint("straight", "ahead", 0),), 0, "front"),
        # a turn wins over a straight hint of the same keyphrase ("turn left, walk straight")
        ((hint("straight", "ahead", 2), hint("turn", "left", 2)), 2, "left"),
        # hints of other keyphrases, level and stop hints name no view
        ((hint("turn", "left", 1),), 0, None),
        ((hint("level", "up", 0), hint("stop", "the rug", 0)), 0, None),
        ((), 0, None),
    ],
)
def test_preferred_view(hints: tuple[NavHint, ...], k: int, view: str | None) -> None:
    got = preferred_view(hints, k)
    assert (CAMERA_NAMES[got] if got is not None else None) == view


def _first_two_views(env: NavEnv, config: ClipNavConfig) -> list[str]:
    # front scores best, left second; KGS stays under the threshold, so keyphrase 0 stays
    rows = [[[0.5, 0.0], [0.3, 0.0], [0.1, 0.0], [0.1, 0.0]]] * 2
    nav = ClipNav(ScriptedScorer(rows), config)
    nav.reset(TURN_THEN_BEDROOM, NavContext(env.navmap, np.random.default_rng(0)))
    assert nav.keyphrases == ["walk into the bedroom", "go to the bed"]
    assert nav.activity == "the bed"  # no AC: the stop landmark stops the episode
    views = []
    for _ in range(2):
        action, d = nav.act(env.teleport(Pose2D(1.5, 1.0, 0.0)))
        assert isinstance(action, Waypoint)
        views.append(d.data["chosen_view"])
    return views


def test_turn_hint_picks_its_view_on_the_first_decision_of_its_keyphrase(env: NavEnv) -> None:
    assert _first_two_views(env, ClipNavConfig()) == ["left", "front"]
    assert _first_two_views(env, ClipNavConfig(follow_hints=False)) == ["front", "front"]
