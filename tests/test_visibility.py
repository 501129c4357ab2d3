"""Ray-cast visibility of objects (sim/visibility.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from clipnav.sim.control import RobotHandles
from clipnav.sim.geometry import Pose2D
from clipnav.sim.scene import Scene, SceneMeta, SceneObject, load_scene, write_scene_dir
from clipnav.sim.visibility import (
    box_sample_points,
    geom_ids_by_label,
    object_visible,
    robot_camera_xyz,
    visible_objects,
)

# A wall at x in [0.9, 1.0] for y in [-1, 1]; a vase behind it, a ball in the open, a
# coin-sized box on the floor right next to the robot.
VASE = SceneObject("obj_vase", "vase", None, (2.0, 0.0, 0.4), (0.3, 0.3, 0.8))
BALL = SceneObject("obj_ball", "ball", None, (0.0, 2.5, 0.3), (0.6, 0.6, 0.6))
COIN = SceneObject("obj_coin", "coin", None, (0.3, -0.1, 0.02), (0.05, 0.05, 0.04))


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    body = """
      <geom name="room_1/floor" type="plane" size="5 5 0.1"/>
      <geom name="wall_1/a" type="box" size="0.05 1 1.25" pos="0.95 0 1.25"/>
      <geom name="obj_vase/body" type="cylinder" size="0.15 0.4" pos="2 0 0.4"/>
      <geom name="obj_ball/ball" type="sphere" size="0.3" pos="0 2.5 0.3"/>
      <geom name="obj_coin/c" type="box" size="0.025 0.025 0.02" pos="0.3 -0.1 0.02"/>
    """
    xml = f'<mujoco><include file="robot.xml"/><worldbody>{body}</worldbody></mujoco>'
    meta = SceneMeta(
        name="vis", source="apartment", bounds=((-5, -5), (5, 5)), objects=(VASE, BALL, COIN)
    )
    directory = tmp_path_factory.mktemp("vis")
    write_scene_dir(directory, xml, meta)
    return load_scene(directory)


def at(scene: Scene, pose: Pose2D) -> tuple[mujoco.MjData, np.ndarray]:
    data = mujoco.MjData(scene.model)
    RobotHandles.of(scene.model).set_pose(scene.model, data, pose)
    return data, robot_camera_xyz(scene.model, data)


def test_geom_ids_by_label(scene: Scene) -> None:
    ids = geom_ids_by_label(scene.model)
    assert set(ids) >= {"room_1", "wall_1", "obj_vase", "obj_ball", "obj_coin", "robot"}
    names = [mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in ids["robot"]]
    assert sorted(names) == ["robot/base", "robot/head", "robot/mast", "robot/nose"]


def test_behind_a_wall_is_hidden_and_in_the_open_is_visible(scene: Scene) -> None:
    ids = geom_ids_by_label(scene.model)
    data, cam = at(scene, Pose2D(0.0, 0.0, 0.0))
    np.testing.assert_allclose(cam, [0.0, 0.0, 1.3])
    assert not object_visible(scene.model, data, VASE, ids["obj_vase"], cam)
    assert object_visible(scene.model, data, BALL, ids["obj_ball"], cam)
    # Step around the wall's end: the vase comes into view.
    data, cam = at(scene, Pose2D(0.5, 2.0, 0.0))
    assert object_visible(scene.model, data, VASE, ids["obj_vase"], cam)
    assert not object_visible(scene.model, data, BALL, ids["obj_ball"], cam, max_distance=0.5)


def test_vertical_field_of_view(scene: Scene) -> None:
    ids = geom_ids_by_label(scene.model)
    data, cam = at(scene, Pose2D(0.0, 0.0, 0.0))
    # 1.3 m above a coin 0.32 m away: ~75 deg below the horizon, outside +-45 deg.
    assert not object_visible(scene.model, data, COIN, ids["obj_coin"], cam)
    assert object_visible(scene.model, data, COIN, ids["obj_coin"], cam, vertical_fov=170.0)
    assert visible_objects(scene.model, data, scene.meta, cam) == ["obj_ball"]


def test_box_sample_points_respect_yaw() -> None:
    obj = SceneObject("obj_1", "shelf", None, (1.0, 2.0, 0.5), (2.0, 0.2, 1.0), yaw=np.pi / 2)
    pts = box_sample_points(obj)
    assert pts.shape == (16, 3)
    np.testing.assert_allclose(pts[0], [1.0, 2.0, 0.5])
    np.testing.assert_allclose(pts[1], [1.0, 2.0, 1.0])  # top centre
    # Rotated by 90 deg the long side runs along y.
    assert np.ptp(pts[:, 1]) == pytest.approx(2.0 * 0.8)
    assert np.ptp(pts[:, 0]) == pytest.approx(0.2 * 0.8)
