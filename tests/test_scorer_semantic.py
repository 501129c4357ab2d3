"""Semantic-oracle scorer against hand-counted pixel shares (navigator/scorers/semantic.py)."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from clipnav.navigator.scorers import GroundingScorer, ScorerError
from clipnav.navigator.scorers import semantic as semantic_module
from clipnav.navigator.scorers.semantic import GeomLabel, SemanticScorer
from clipnav.sim.errors import ConfigError
from clipnav.sim.render import CameraRig
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Room, Scene, SceneMeta, SceneObject, load_scene, write_scene_dir
from clipnav.sim.types import Views

# Robot at the origin facing +x. Front: a wall with a white towel rack on it; left (+y): a
# blue towel; back (-x): a red towel; right: nothing but floor, ceiling and far walls.
BODY = """
  <light pos="0 0 2.4" dir="0 0 -1"/>
  <geom name="room_1/floor" type="plane" size="4 4 0.1"/>
  <geom name="room_1/ceiling" type="box" size="4 4 0.05" pos="0 0 2.65"/>
  <geom name="wall_1/a" type="box" size="0.05 4 1.3" pos="2.0 0 1.3"/>
  <geom name="wall_2/a" type="box" size="0.05 4 1.3" pos="-3.0 0 1.3"/>
  <geom name="wall_3/a" type="box" size="4 0.05 1.3" pos="0 3.0 1.3"/>
  <geom name="wall_4/a" type="box" size="4 0.05 1.3" pos="0 -3.0 1.3"/>
  <geom name="obj_rack/bar" type="box" size="0.05 0.5 0.25" pos="1.9 0 1.3" rgba="1 1 1 1"/>
  <geom name="obj_blue/cloth" type="box" size="0.4 0.05 0.4" pos="0 1.5 1.3" rgba="0 0 1 1"/>
  <geom name="obj_red/cloth" type="box" size="0.05 0.4 0.4" pos="-1.5 0 1.3" rgba="1 0 0 1"/>
"""
ROOM = Room("room_1", "bathroom", "bathroom 1", ((-4, -4), (4, -4), (4, 4), (-4, 4)))
OBJECTS = (
    SceneObject("obj_rack", "towel rack", "room_1", (1.9, 0, 1.3), (0.1, 1.0, 0.5), 0, ("white",)),
    SceneObject("obj_blue", "towel", "room_1", (0, 1.5, 1.3), (0.8, 0.1, 0.8), 0, ("blue",)),
    SceneObject("obj_red", "towel", "room_1", (-1.5, 0, 1.3), (0.1, 0.8, 0.8), 0, ("red",)),
)
ROBOT = RobotConfig(width=32, height=32, segmentation=True)
REF = 0.05


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    xml = f'<mujoco><include file="robot.xml"/><worldbody>{BODY}</worldbody></mujoco>'
    meta = SceneMeta(
        name="bath", source="apartment", bounds=((-4, -4), (4, 4)), rooms=(ROOM,), objects=OBJECTS
    )
    directory = tmp_path_factory.mktemp("bath")
    write_scene_dir(directory, xml, meta, ROBOT)
    return load_scene(directory, ROBOT)


@pytest.fixture(scope="module")
def rendered(scene: Scene) -> Iterator[Views]:
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    with CameraRig(scene.model, scene.robot) as rig:
        yield rig.render(data)


def geom(scene: Scene, name: str) -> int:
    return mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, name)


def test_label_table_from_scene(scene: Scene) -> None:
    oracle = SemanticScorer.from_scene(scene)
    assert oracle.labels[geom(scene, "obj_rack/bar")] == GeomLabel(("towel rack",), ("white",))
    assert oracle.labels[geom(scene, "obj_red/cloth")] == GeomLabel(("towel",), ("red",))
    room = GeomLabel(("bathroom", "bathroom 1"))
    assert oracle.labels[geom(scene, "room_1/floor")] == room
    assert oracle.labels[geom(scene, "room_1/ceiling")] == room
    for unlabelled in ("wall_1/a", "robot/base", "robot/mast"):
        assert geom(scene, unlabelled) not in oracle.labels
    assert len(oracle.labels) == 5
    assert oracle.n_geoms == scene.model.ngeom


@pytest.mark.parametrize(
    ("phrase", "geoms"),
    [
        ("go to the towel rack", ["obj_rack/bar"]),
        ("the blue towel", ["obj_blue/cloth"]),
        ("replace the towels", ["obj_blue/cloth", "obj_red/cloth"]),
        ("the red towel on the towel rack", ["obj_red/cloth", "obj_rack/bar"]),
        ("the white towel", []),
        ("enter the bathroom", ["room_1/floor", "room_1/ceiling"]),
        ("go to bathroom 1", ["room_1/floor", "room_1/ceiling"]),
        ("go to the kitchen", []),
    ],
)
def test_rendered_scores_are_pixel_shares(
    scene: Scene, rendered: Views, phrase: str, geoms: list[str]
) -> None:
    oracle = SemanticScorer.from_scene(scene, reference_share=REF)
    seg = rendered.segmentation
    assert seg is not None and seg.shape == (4, 32, 32)
    ids = [geom(scene, g) for g in geoms]
    share = np.isin(seg, ids).mean(axis=(1, 2))  # [4], by hand from the geom names
    np.testing.assert_allclose(oracle.shares(rendered, [phrase])[:, 0], share)
    np.testing.assert_allclose(oracle.score(rendered, [phrase])[:, 0], share / (share + REF))


def test_render_shows_what_the_layout_says(scene: Scene, rendered: Views) -> None:
    # Guards the test above against a render that sees nothing.
    oracle = SemanticScorer.from_scene(scene)
    share = oracle.shares(rendered, ["the towel rack", "the blue towel", "the red towel"])
    front, left, back, right = share
    assert front[0] > 0.02 and left[0] == 0 and back[0] == 0 and right[0] == 0
    assert left[1] > 0.05 and front[1] == back[1] == right[1] == 0
    assert back[2] > 0.05 and front[2] == left[2] == right[2] == 0


def test_hand_made_segmentation() -> None:
    labels = {
        0: GeomLabel(("towel rack",), ("white",)),
        1: GeomLabel(("towel",), ("blue",)),
        2: GeomLabel(("bedroom", "bedroom 2")),
        3: GeomLabel(("bedroom", "bedroom 1")),
    }
    oracle = SemanticScorer(labels, n_geoms=5, reference_share=0.1)
    seg = np.full((2, 4, 5), -1, dtype=np.int32)  # 20 pixels a view
    seg[0, 0, :] = 0  # 5 px towel rack
    seg[0, 1, :2] = 1  # 2 px towel
    seg[0, 2, :] = 2  # 5 px bedroom 2
    seg[0, 3, :] = 4  # 5 px unlabelled geom
    seg[1, :, :] = 3  # 20 px bedroom 1
    views = Views(rgb=np.zeros((2, 4, 5, 3), np.uint8), segmentation=seg)
    phrases = [
        "go to the towel rack",
        "blue towels",
        "enter the bedroom",
        "go to bedroom 2",
        "sofa",
    ]
    shares = np.array(
        [
            [5 / 20, 2 / 20, 5 / 20, 5 / 20, 0.0],
            [0.0, 0.0, 20 / 20, 0.0, 0.0],
        ]
    )
    np.testing.assert_allclose(oracle.shares(views, phrases), shares)
    g = oracle.score(views, phrases)
    np.testing.assert_allclose(g, shares / (shares + 0.1))
    assert g[0, 0] == pytest.approx(0.25 / 0.35)  # 0.714...
    assert g[1, 2] == pytest.approx(1 / 1.1)  # never saturates at 1
    assert g.dtype == np.float64 and g.shape == (2, 5)


def test_longest_name_wins_and_colours_bind_to_their_noun() -> None:
    labels = {0: GeomLabel(("towel rack",), ("white",)), 1: GeomLabel(("towel",), ("grey",))}
    oracle = SemanticScorer(labels, n_geoms=2)
    assert oracle.mentions("the towel rack") == [(("towel", "rack"), frozenset())]
    assert oracle.mentions("the gray towel on the white towel rack") == [
        (("towel",), frozenset({"gray"})),
        (("towel", "rack"), frozenset({"white"})),
    ]
    assert oracle.matches("the gray towel").tolist() == [False, False, True]  # grey == gray
    assert oracle.matches("the red towel on the towel rack").tolist() == [False, True, False]


def test_oracle_identity_and_errors() -> None:
    oracle = SemanticScorer({0: GeomLabel(("sofa",))}, n_geoms=1)
    assert isinstance(oracle, GroundingScorer)
    assert oracle.name == "semantic-oracle" and oracle.is_oracle and oracle.needs_segmentation
    assert "Not CLIP" in (semantic_module.__doc__ or "")
    assert "not CLIP" in (SemanticScorer.__doc__ or "")
    rgb = np.zeros((4, 8, 8, 3), np.uint8)
    with pytest.raises(ScorerError, match=r"needs views.segmentation; render with"):
        oracle.score(Views(rgb=rgb), ["sofa"])
    bad = np.full((4, 8, 8), 3, np.int32)
    with pytest.raises(ScorerError, match=r"geom ids in \[3, 3\] but the scene has 1 geoms"):
        oracle.score(Views(rgb=rgb, segmentation=bad), ["sofa"])
    with pytest.raises(ScorerError, match="no phrases"):
        oracle.score(Views(rgb=rgb, segmentation=np.zeros((4, 8, 8), np.int32)), [])
    with pytest.raises(ConfigError, match=r"reference_share must be in \(0, 1\]"):
        SemanticScorer({}, n_geoms=1, reference_share=0.0)
    with pytest.raises(ConfigError, match=r"geom ids \[7\] are outside \[0, 1\)"):
        SemanticScorer({7: GeomLabel(("sofa",))}, n_geoms=1)
