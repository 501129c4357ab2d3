"""Approach before stop, in a corridor built here: the robot sees a cabinet at the far end
from 7 m away and must stop within the approach distance of it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from clipnav.navigator.base import Decision, NavContext
from clipnav.navigator.mapping.approach import ApproachConfig, approach_goal, target_distance
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D, distance_to_box
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Room, SceneMeta, SceneObject, load_scene, write_scene_dir
from clipnav.sim.types import STOP

ROBOT = RobotConfig(width=64, height=64, depth=True, segmentation=True)
CABINET = ((8.55, 0.75, 0.6), (0.5, 1.0, 1.2))  # centre, size: at the corridor's end


def corridor_xml() -> str:
    """9 x 1.5 m corridor along +x, walls 2.5 m high, a cabinet against the end wall."""
    wall = 'rgba="0.8 0.8 0.8 1"'
    (cx, cy, cz), (sx, sy, sz) = CABINET
    geoms = [
        '<geom name="room_1/floor" type="box" size="4.5 0.75 0.01" pos="4.5 0.75 -0.01" '
        'rgba="0.5 0.4 0.3 1"/>',
        f'<geom name="wall_0/a" type="box" size="4.6 0.05 1.25" pos="4.5 -0.05 1.25" {wall}/>',
        f'<geom name="wall_1/a" type="box" size="4.6 0.05 1.25" pos="4.5 1.55 1.25" {wall}/>',
        f'<geom name="wall_2/a" type="box" size="0.05 0.75 1.25" pos="-0.05 0.75 1.25" {wall}/>',
        f'<geom name="wall_3/a" type="box" size="0.05 0.75 1.25" pos="9.05 0.75 1.25" {wall}/>',
        f'<geom name="obj_1/body" type="box" size="{sx / 2} {sy / 2} {sz / 2}" '
        f'pos="{cx} {cy} {cz}" rgba="0.7 0.2 0.2 1"/>',
    ]
    return (
        '<mujoco><visual><global offwidth="640" offheight="480"/></visual>'
        '<include file="robot.xml"/><worldbody><light pos="4.5 0.75 3" dir="0 0 -1"/>'
        + "".join(geoms)
        + "</worldbody></mujoco>"
    )


def corridor_meta() -> SceneMeta:
    (c, size) = CABINET
    return SceneMeta(
        name="corridor",
        source="apartment",
        bounds=((0, 0), (9, 1.5)),
        rooms=(Room("room_1", "hallway", "hallway", ((0, 0), (9, 0), (9, 1.5), (0, 1.5))),),
        objects=(SceneObject("obj_1", "cabinet", "room_1", c, size, 0.0, ("red",)),),
        doors=(),
        style="A",
    )


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    d: Path = tmp_path_factory.mktemp("corridor") / "corridor"
    write_scene_dir(d, corridor_xml(), corridor_meta())
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        yield e


def cabinet_distance(xy: np.ndarray) -> float:
    (c, size) = CABINET
    return distance_to_box(xy, np.asarray(c), np.asarray(size), 0.0)


def drive(env: NavEnv, nav: ClipNav, start: Pose2D, instruction: str, steps: int) -> list[Decision]:
    """Run ``nav`` from ``start`` for at most ``steps`` decisions; its decisions."""
    obs, _ = env.reset(options={"pose": start})
    nav.reset(instruction, NavContext(env.navmap, np.random.default_rng(0)))
    decisions = []
    for _ in range(steps):
        action, decision = nav.act(obs)
        decisions.append(decision)
        if action is STOP:
            break
        obs, *_ = env.step(action)
    return decisions


@pytest.mark.parametrize("distance", [1.0, 2.0])
def test_clip_nav_approaches_the_grounded_cabinet_before_stopping(
    env: NavEnv, distance: float
) -> None:
    scorer = SemanticScorer.from_scene(env.scene)
    options = ContinuousConfig(approach=True, approach_distance=distance)
    config = ClipNavConfig(ac_threshold=0.1, continuous=options)
    nav = ClipNav(scorer, config)
    start = Pose2D(0.6, 0.75, 0.0)
    assert cabinet_distance(start.xy) > 7.0
    decisions = drive(env, nav, start, "Walk down the hallway and open the red cabinet.", 20)
    actions = [d.action for d in decisions]
    assert actions[-1] == "stop" and "approach" in actions
    final = cabinet_distance(env.pose.xy)
    # the target points are on the cabinet's face; the stop is within the distance of
    # them (plus the controller's 0.1 m reach tolerance and a cell), and not far short
    assert final <= distance + 0.2
    assert final >= distance - 0.6


def test_without_approach_clip_nav_stops_where_it_sees_the_target(env: NavEnv) -> None:
    scorer = SemanticScorer.from_scene(env.scene)
    nav = ClipNav(scorer, ClipNavConfig(ac_threshold=0.1))
    instruction = "Walk down the hallway and open the red cabinet."
    decisions = drive(env, nav, Pose2D(0.6, 0.75, 0.0), instruction, 5)
    assert decisions[-1].stop_reason == "activity_grounded"
    assert cabinet_distance(env.pose.xy) > 4.0


def test_no_goal_when_no_navigable_point_is_closer(env: NavEnv) -> None:
    planner = Planner(env.navmap)
    here = np.array([8.0, 0.75])  # as close as the robot can get: 0.3 m from the face
    planner.plan_from(here)
    points = np.array([[8.3, 0.75], [8.3, 0.5]])
    cfg = ApproachConfig(distance=0.1)  # unreachable: no cell within 0.1 m
    assert approach_goal(env.navmap, planner.distance, points, here, cfg) is None
    far = np.array([3.0, 0.75])
    planner.plan_from(far)
    goal = approach_goal(env.navmap, planner.distance, points, far, ApproachConfig(distance=1.0))
    assert goal is not None
    d = target_distance(env.navmap, points)[goal]
    assert 0.9 <= d <= 1.0  # the nearest cell (from the robot) within the distance


def test_approach_config_validation() -> None:
    with pytest.raises(ConfigError, match="need distance > 0 and min_gain >= 0 m, got 0.0"):
        ApproachConfig(distance=0.0)
    with pytest.raises(ConfigError, match="stride must be >= 1 pixel, got 0"):
        ApproachConfig(stride=0)


def test_near_landmark_keeps_the_points_of_the_instance_beside_it() -> None:
    from clipnav.navigator.mapping.approach import LANDMARK_SLACK, near_landmark

    near = np.array([[5.0, 0.0], [5.2, 0.1]])  # 0.5 and 0.3 m from the landmark at x = 5.5
    far = np.array([[1.0, 0.0], [1.2, 0.0]])
    kept = near_landmark(np.concatenate([far, near]), np.array([[5.5, 0.1]]))
    np.testing.assert_allclose(kept, near)
    assert LANDMARK_SLACK < 5.5 - 1.2 - 0.3  # the far instance is well outside the slack


TWO_CABINETS = (
    ("obj_1", "cabinet", (3.5, 0.2, 0.5), (0.5, 0.4, 1.0)),  # halfway, against the south wall
    ("obj_2", "cabinet", (8.6, 0.5, 0.6), (0.5, 0.8, 1.2)),  # at the end, beside the lamp
    ("obj_3", "lamp", (8.6, 1.2, 0.8), (0.3, 0.3, 1.6)),
)


@pytest.fixture(scope="module")
def two_cabinets(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    """The corridor with a cabinet halfway and another at the end, beside a lamp."""
    xml = corridor_xml().split('<geom name="obj_1/body"')[0]
    for oid, _, (x, y, z), (sx, sy, sz) in TWO_CABINETS:
        xml += (
            f'<geom name="{oid}/body" type="box" size="{sx / 2} {sy / 2} {sz / 2}" '
            f'pos="{x} {y} {z}" rgba="0.7 0.2 0.2 1"/>'
        )
    xml += "</worldbody></mujoco>"
    meta = corridor_meta()
    objects = tuple(
        SceneObject(oid, cat, "room_1", c, size, 0.0, ("red",))
        for oid, cat, c, size in TWO_CABINETS
    )
    d: Path = tmp_path_factory.mktemp("two_cabinets") / "two_cabinets"
    write_scene_dir(d, xml, replace(meta, objects=objects))
    with NavEnv(load_scene(d, ROBOT), EnvConfig(robot=ROBOT)) as e:
        yield e


@pytest.mark.parametrize("confirm", [False, True])
def test_confirm_landmark_approaches_the_cabinet_beside_the_lamp(
    two_cabinets: NavEnv, confirm: bool
) -> None:
    env = two_cabinets
    scorer = SemanticScorer.from_scene(env.scene)
    options = ContinuousConfig(approach=True, confirm_landmark=confirm)
    config = ClipNavConfig(ac_threshold=0.1, continuous=options)
    nav = ClipNav(scorer, config)
    instruction = "Walk down the hallway and open the cabinet beside the lamp."
    decisions = drive(env, nav, Pose2D(0.6, 0.9, 0.0), instruction, 20)
    assert decisions[-1].stop_reason == "activity_grounded"
    (c1, s1), (c2, s2) = ((np.asarray(c), np.asarray(s)) for _, _, c, s in TWO_CABINETS[:2])
    first = distance_to_box(env.pose.xy, c1, s1, 0.0)
    beside = distance_to_box(env.pose.xy, c2, s2, 0.0)
    if confirm:
        assert beside <= 1.2 and first > 2.0
    else:  # a category-level grounder approaches the first cabinet it sees
        assert first <= 1.2 and beside > 2.0
