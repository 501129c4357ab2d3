"""Random walk, CLIP-Nav and Seq CLIP-Nav decisions on the two-room test house."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.waypoints import WaypointChooser, WaypointConfig
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.clip_nav_state import Mode
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene
from clipnav.sim.types import STOP, Views, Waypoint

from tests.scenes import write_house

ROBOT = RobotConfig(width=64, height=64)


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    d = write_house(tmp_path_factory.mktemp("house") / "house")
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        yield e


class ScriptedScorer(GroundingScorer):
    """A test double, not a grounding model: returns queued (4, n) score rows in order."""

    name = "scripted-test-double"
    is_oracle = False
    needs_segmentation = False

    def __init__(self, rows: Sequence[Sequence[Sequence[float]]]) -> None:
        self.rows = [np.asarray(r, dtype=np.float64) for r in rows]
        self.calls: list[list[str]] = []

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        self.calls.append(list(phrases))
        return self.rows[min(len(self.calls) - 1, len(self.rows) - 1)]


def obs_at(env: NavEnv, pose: Pose2D):  # type: ignore[no-untyped-def]
    return env.teleport(pose)


def test_waypoint_rule_picks_point_along_view_centre(env: NavEnv) -> None:
    chooser = WaypointChooser(env.navmap, WaypointConfig())
    pose = Pose2D(0.8, 2.0, 0.0)
    wp = chooser.best(pose, 0)  # front camera looks along +x
    assert wp is not None
    assert wp[0] == pytest.approx(0.8 + 1.75, abs=0.1) and wp[1] == pytest.approx(2.0, abs=0.1)
    right = chooser.best(pose, 3)  # -y
    assert right is not None and right[1] == pytest.approx(2.0 - 1.75, abs=0.1)
    # the back camera looks at the wall 0.8 m behind: nothing 1-2.5 m away is navigable
    assert chooser.best(pose, 2) is None
    # candidates near a visited node are skipped
    avoided = chooser.best(pose, 0, avoid=[wp])
    assert avoided is not None and np.hypot(avoided[0] - wp[0], avoided[1] - wp[1]) >= 0.6


def test_waypoints_are_in_line_of_sight(env: NavEnv) -> None:
    chooser = WaypointChooser(env.navmap)
    pose = Pose2D(3.3, 0.6, 0.0)  # facing the dividing wall, door to the upper left
    for view in range(4):
        for p in chooser.candidates(pose, view):
            assert env.navmap.grid_line_of_sight(pose.xy, p)


def test_random_walk_budget_and_determinism(env: NavEnv) -> None:
    def walk(seed: int) -> list[tuple[float, float] | None]:
        nav = RandomWalk(RandomWalkConfig(steps=3))
        nav.reset("anything", NavContext(env.navmap, np.random.default_rng(seed)))
        obs = obs_at(env, Pose2D(1.5, 1.0, 0.0))
        out = []
        for _ in range(4):
            action, d = nav.act(obs)
            out.append(d.waypoint)
            if action is STOP:
                assert d.stop_reason == "budget"
                break
        return out

    a, b, c = walk(1), walk(1), walk(2)
    assert len(a) == 4 and a[-1] is None and a == b and a != c


def test_clip_nav_advances_keyphrase_and_stops_on_activity(env: NavEnv) -> None:
    # two keyphrases ("enter the bedroom", "go to the bed") then AC "make the bed"
    rows = [
        [[0.1, 0.2], [0.9, 0.1], [0.1, 0.1], [0.1, 0.1]],  # KGS 0.9 on left: advance
        [[0.7, 0.3], [0.2, 0.2], [0.1, 0.1], [0.1, 0.1]],  # front chosen, at last keyphrase
        [[0.2, 0.95], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]],  # AC 0.95: stop
    ]
    scorer = ScriptedScorer(rows)
    nav = ClipNav(scorer, ClipNavConfig(kgs_threshold=0.6, ac_threshold=0.6))
    nav.reset(
        "Go to the bed inside the bedroom and make the bed.",
        NavContext(env.navmap, np.random.default_rng(0)),
    )
    assert nav.keyphrases == ["enter the bedroom", "go to the bed"]
    assert nav.activity == "make the bed"
    pose = Pose2D(1.5, 1.0, 0.0)
    a1, d1 = nav.act(obs_at(env, pose))
    assert (
        isinstance(a1, Waypoint)
        and d1.data["chosen_view"] == "left"
        and d1.data["advanced_to"] == 1
    )
    assert scorer.calls[0] == ["enter the bedroom", "make the bed"]
    a2, d2 = nav.act(obs_at(env, pose))
    assert isinstance(a2, Waypoint) and d2.data["chosen_view"] == "front"
    assert scorer.calls[1] == ["go to the bed", "make the bed"]
    a3, d3 = nav.act(obs_at(env, pose))
    assert a3 is STOP and d3.stop_reason == "activity_grounded" and d3.data["ac_score"] == 0.95


def test_activity_is_not_a_stop_before_the_last_keyphrase(env: NavEnv) -> None:
    rows = [[[0.2, 0.99], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]]
    nav = ClipNav(ScriptedScorer(rows), ClipNavConfig())
    nav.reset(
        "Go to the bed inside the bedroom and make the bed.",
        NavContext(env.navmap, np.random.default_rng(0)),
    )
    action, d = nav.act(obs_at(env, Pose2D(1.5, 1.0, 0.0)))
    assert isinstance(action, Waypoint) and d.stop_reason is None


def test_an_objects_own_activity_threshold_decides_the_stop(env: NavEnv) -> None:
    # one keyphrase, then AC "make the bed" at 0.95: a stop at 0.6, none at the bed's 0.97
    rows = [[[0.9, 0.95], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]]
    for table, stops in (((), True), ((("bed", 0.97), ("sofa", 0.5)), False)):
        nav = ClipNav(ScriptedScorer(rows), ClipNavConfig(ac_threshold=0.6, ac_thresholds=table))
        nav.reset(
            "Go to the bedroom and make the bed.", NavContext(env.navmap, np.random.default_rng(0))
        )
        assert nav.keyphrases == ["go to the bedroom"]
        nav.act(obs_at(env, Pose2D(1.5, 1.0, 0.0)))  # grounds the keyphrase
        action, d = nav.act(obs_at(env, Pose2D(1.5, 1.0, 0.0)))
        assert (action is STOP) == stops
        assert d.data["ac_threshold"] == (0.6 if stops else 0.97)


def test_best_view_without_waypoint_falls_back_to_next_best(env: NavEnv) -> None:
    rows = [[[0.2, 0.1], [0.3, 0.1], [0.9, 0.1], [0.1, 0.1]]]  # back is best but faces a wall
    nav = ClipNav(ScriptedScorer(rows), ClipNavConfig())
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    _, d = nav.act(obs_at(env, Pose2D(0.8, 2.0, 0.0)))
    assert d.data["chosen_view"] == "left"


def test_step_budget_stops(env: NavEnv) -> None:
    nav = ClipNav(ScriptedScorer([[[0.1, 0.1]] * 4]), ClipNavConfig(max_steps=2))
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    pose = Pose2D(1.5, 1.0, 0.0)
    reasons = [nav.act(obs_at(env, pose))[1].stop_reason for _ in range(3)]
    assert reasons == [None, None, "budget"]


def rows_with_front(values: Sequence[float]) -> list[list[list[float]]]:
    """Score rows giving every view the same KGS, so the chosen KGS is ``v`` (AC stays 0)."""
    return [[[v, 0.0]] * 4 for v in values]


SEQ = ClipNavConfig(
    sequence=True, sgs_window=2, sgs_threshold=0.3, backtrack_nodes=1, max_backtracks=1
)
POSES = [Pose2D(1.0, 1.0, 0.0), Pose2D(2.0, 1.0, 0.0), Pose2D(3.0, 1.0, 0.0), Pose2D(3.0, 2.0, 0.0)]


def test_seq_clip_nav_backtracks_when_the_trail_is_lost(env: NavEnv) -> None:
    nav = ClipNav(ScriptedScorer(rows_with_front([0.5, 0.5, 0.1, 0.1, 0.1, 0.1])), SEQ)
    assert nav.name == "seq-clip-nav"
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    sgs, actions = [], []
    for pose in POSES:
        action, d = nav.act(obs_at(env, pose))
        sgs.append(d.data["sgs"])
        actions.append(d.action)
    # SGS over the last 2 nodes: 0.5 (one node), 0.5, 0.3, 0.1 < 0.3 after reaching 0.5
    assert sgs == pytest.approx([0.5, 0.5, 0.3, 0.1])
    assert actions == ["waypoint", "waypoint", "waypoint", "backtrack"]
    assert isinstance(action, Waypoint)  # one node back, along the planner's path
    assert (action.x, action.y) == pytest.approx((3.0, 1.0), abs=0.06)
    assert d.data["backtracks"] == 1 and (3.0, 2.0) in nav.state.excluded
    # back at (3, 1): the abandoned node is not chosen again
    _, d = nav.act(obs_at(env, POSES[2]))
    assert d.action == "waypoint" and np.hypot(d.waypoint[0] - 3.0, d.waypoint[1] - 2.0) >= 0.6


def test_seq_clip_nav_backtracks_around_a_wall_not_through_it(env: NavEnv) -> None:
    """The node to go back to is in the kitchen and the robot is in the bedroom: the
    straight line crosses the wall, so it drives back through the door, leg by leg."""
    poses = [Pose2D(2.0, 1.0, 0.0), Pose2D(3.0, 1.0, 0.0), Pose2D(5.0, 0.7, 0.0)]
    rows = rows_with_front([0.5, 0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1])
    nav = ClipNav(ScriptedScorer(rows), SEQ)
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    for pose in poses[:2] + [Pose2D(3.0, 0.7, 0.0)]:
        nav.act(obs_at(env, pose))
    action, d = nav.act(obs_at(env, poses[2]))  # SGS 0.1 < 0.3 after 0.5: back to (3, 0.7)
    assert d.action == "backtrack" and d.data["backtracks"] == 1
    assert not env.navmap.grid_line_of_sight(np.array([5.0, 0.7]), np.array([3.0, 0.7]))
    nm = env.navmap
    legs = [(action.x, action.y)]
    while d.action == "backtrack" and len(legs) < 6:
        here = np.array(legs[-1])
        start = np.array([poses[2].x, poses[2].y]) if len(legs) == 1 else np.array(legs[-2])
        # each leg is straight from the centre of the cell it starts in
        assert nm.grid_line_of_sight(nm.cell_to_world(nm.world_to_cell(start)), here)
        action, d = nav.act(obs_at(env, Pose2D(float(here[0]), float(here[1]), 0.0)))
        if d.action == "backtrack":
            legs.append((action.x, action.y))
    assert len(legs) >= 2 and legs[0][1] > 1.4  # by the door, in straight legs
    assert legs[-1] == pytest.approx((3.0, 0.7), abs=0.06)
    assert d.action == "waypoint" and nav.state.mode is Mode.EXPLORE  # arrived: on again
    assert nav.state.return_to is None


def test_seq_clip_nav_does_not_backtrack_before_anything_was_grounded(env: NavEnv) -> None:
    nav = ClipNav(ScriptedScorer(rows_with_front([0.1] * 4)), SEQ)
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    assert [nav.act(obs_at(env, p))[1].action for p in POSES] == ["waypoint"] * 4


def test_seq_clip_nav_respects_max_backtracks(env: NavEnv) -> None:
    values = [0.5, 0.5, 0.1, 0.1, 0.5, 0.5, 0.1, 0.1]
    nav = ClipNav(ScriptedScorer(rows_with_front(values)), SEQ)
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    counts = [nav.act(obs_at(env, POSES[i % 4]))[1].data["backtracks"] for i in range(12)]
    assert counts[-1] == 1 and counts.index(1) == 3  # one backtrack, where the SGS fell


def test_plain_clip_nav_never_backtracks(env: NavEnv) -> None:
    low = [[0.05, 0.0]] * 4
    nav = ClipNav(ScriptedScorer([low]), ClipNavConfig(sgs_window=1, sgs_threshold=0.9))
    nav.reset(
        "Go to the kitchen and clean the sink.", NavContext(env.navmap, np.random.default_rng(0))
    )
    _, d = nav.act(obs_at(env, Pose2D(1.5, 1.0, 0.0)))
    _, d = nav.act(obs_at(env, Pose2D(3.2, 1.0, 0.0)))
    assert d.action == "waypoint" and "sgs" not in d.data


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"kgs_threshold": 1.5},
            "kgs_threshold must be in [0, 1] (scores are normalised), got 1.5",
        ),
        ({"breakdown": "magic"}, "breakdown must be one of"),
        ({"sgs_window": 0}, "need sgs_window >= 1"),
    ],
)
def test_config_validation(kwargs: dict, message: str) -> None:
    with pytest.raises(
        ConfigError,
        match=message.replace("[", r"\[")
        .replace("]", r"\]")
        .replace("(", r"\(")
        .replace(")", r"\)"),
    ):
        ClipNavConfig(**kwargs)


def test_scene_file_unused(tmp_path: Path) -> None:
    """RandomWalk refuses a negative budget."""
    with pytest.raises(ConfigError, match="steps must be >= 0"):
        RandomWalkConfig(steps=-1)
