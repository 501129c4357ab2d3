"""Where grounding data's cameras stand: door poses face the doorway, front doors get none."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.tools.grounding.poses import DOOR_RANGE, door_poses, interior_doors, sample_poses

from tests.scenes import write_house


@pytest.fixture(scope="module")
def house(tmp_path_factory):
    return write_house(tmp_path_factory.mktemp("house") / "house")


def test_door_poses_turn_one_camera_to_the_doorway():
    from clipnav.sim.robot import CAMERA_YAW_OFFSETS

    xs, ys = np.meshgrid(np.arange(-3, 3.01, 0.1), np.arange(-3, 3.01, 0.1))
    free = np.column_stack([xs.ravel(), ys.ravel()])
    doors = np.array([[0.0, 0.0], [10.0, 10.0]])  # the second has no free cell in range
    poses = door_poses(free, doors[:1], 200, np.random.default_rng(0))
    dist = np.linalg.norm(poses[:, :2], axis=1)
    assert ((dist >= DOOR_RANGE[0] - 1e-9) & (dist <= DOOR_RANGE[1] + 1e-9)).all()
    facing = np.arctan2(-poses[:, 1], -poses[:, 0])  # towards the door at the origin
    cams = poses[:, 2:3] + np.array(CAMERA_YAW_OFFSETS)[None]  # [200, 4] camera yaws
    off = np.abs(np.angle(np.exp(1j * (cams - facing[:, None]))))
    assert (off.min(axis=1) < 4 * 0.15).all()  # one camera within 4 sd of the doorway
    assert len(set(off.argmin(axis=1).tolist())) == 4  # and each camera in turn
    np.testing.assert_array_equal(poses, door_poses(free, doors[:1], 200, np.random.default_rng(0)))
    mixed = sample_poses(free, np.zeros((0, 2)), 10, 0.25, np.random.default_rng(1), doors, 0.4)
    assert mixed.shape == (10, 3)  # 6 uniform, then 4 at doors (no anchors: none near them)
    plain = sample_poses(free, np.zeros((0, 2)), 10, 0.25, np.random.default_rng(1), None, 0.4)
    rng = np.random.default_rng(1)
    idx = rng.integers(0, len(free), 10)
    np.testing.assert_array_equal(
        plain, np.column_stack([free[idx], rng.uniform(-np.pi, np.pi, 10)])
    )


def test_only_doors_between_two_rooms_get_door_poses(house):
    from dataclasses import replace

    from clipnav.sim.scene import Door, load_meta

    meta = load_meta(house)
    front = Door("door_1", ("room_1", None), (0.0, 2.0), 1.0)
    assert interior_doors(replace(meta, doors=(*meta.doors, front))).tolist() == [[4.0, 2.0]]
