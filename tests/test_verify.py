"""Verification before stopping: projection, visibility, crops, evidence fusion by hand."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from clipnav.navigator.mapping.projection import CameraModel
from clipnav.navigator.mapping.verify import (
    Evidence,
    Verifier,
    VerifyConfig,
    crop_box,
    crop_views,
    localize,
    project,
    visible,
)
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.types import Observation, Views

CAM = CameraModel()  # 1.3 m high, 90 degrees: focal 112 px at 224 px
W = H = 224


class CropScorer(GroundingScorer):
    """Scores a view by its mean red channel / 255 (so crops score what they show)."""

    name = "red"
    is_oracle = False
    needs_segmentation = False

    def __init__(self) -> None:
        self.calls: list[int] = []

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        self.calls.append(len(views.rgb))
        red = views.rgb[..., 0].mean(axis=(1, 2)) / 255.0
        return np.repeat(red[:, None], len(phrases), axis=1)


def observation(depth: float = 3.0) -> Observation:
    rgb = np.zeros((4, H, W, 3), dtype=np.uint8)
    return Observation(
        views=Views(rgb=rgb, depth=np.full((4, H, W), depth, dtype=np.float32)),
        pose=Pose2D(0.0, 0.0, 0.0),
    )


def test_a_point_ahead_projects_to_the_image_centre_and_one_to_the_right() -> None:
    pts = np.array([[2.0, 0.0, 1.3], [2.0, -1.0, 1.3], [2.0, 0.0, 0.3]])
    cols, rows, forward = project(pts, Pose2D(0.0, 0.0, 0.0), 0, CAM, W, H)
    # right of the robot is -y; focal 112 px: 112 * 1 / 2 = 56 px right, 112 * 1 / 2 down
    assert cols == pytest.approx([112.0, 168.0, 112.0])
    assert rows == pytest.approx([112.0, 112.0, 168.0])
    assert forward == pytest.approx([2.0, 2.0, 2.0])
    # the left camera (+90 degrees) has the first point 2 m to its right, outside the image
    cols, _, forward = project(pts[:1], Pose2D(0.0, 0.0, 0.0), 1, CAM, W, H)
    assert forward == pytest.approx([0.0], abs=1e-12) and np.isnan(cols[0])


def test_a_point_behind_the_depth_image_is_hidden() -> None:
    pts = np.array([[2.0, 0.0, 1.0], [2.0, 3.0, 1.0]])  # ahead; far to the left (outside)
    seen, _, _ = visible(pts, np.full((H, W), 3.0), Pose2D(0.0, 0.0, 0.0), 0, CAM, 0.3)
    assert seen.tolist() == [True, False]
    wall, _, _ = visible(pts, np.full((H, W), 1.5), Pose2D(0.0, 0.0, 0.0), 0, CAM, 0.3)
    assert wall.tolist() == [False, False]  # 2.0 m behind a wall at 1.5 m (+0.3 slack)
    near, _, _ = visible(pts, np.full((H, W), 1.8), Pose2D(0.0, 0.0, 0.0), 0, CAM, 0.3)
    assert near.tolist() == [True, False]  # 2.0 <= 1.8 + 0.3


def test_the_crop_is_square_at_least_min_side_and_inside_the_image() -> None:
    # box 20 x 10 px around (110, 155): side max(20 * 1.25, 0.33 * 224 = 73.9) -> 74
    box = crop_box(np.array([100.0, 120.0]), np.array([150.0, 160.0]), W, H, 0.25, 0.33)
    assert box == (118, 192, 73, 147)
    # at the image's corner it moves inside
    box = crop_box(np.array([0.0, 10.0]), np.array([220.0, 223.0]), W, H, 0.25, 0.33)
    assert box == (150, 224, 0, 74)
    # larger than the image: the whole image
    assert crop_box(np.array([0.0, 223.0]), np.array([0.0, 223.0]), W, H, 0.25, 0.33) == (
        0,
        224,
        0,
        224,
    )


def test_crops_are_resized_to_the_view_size_by_nearest_neighbour() -> None:
    rgb = np.zeros((4, 4, 4, 3), dtype=np.uint8)
    rgb[1, 2:, 2:, 0] = 200  # view 1: the bottom-right quarter red
    seg = np.arange(64).reshape(4, 4, 4).astype(np.int32)
    out = crop_views(Views(rgb=rgb, segmentation=seg), [(1, (2, 4, 2, 4))])
    assert out.rgb.shape == (1, 4, 4, 3) and (out.rgb[0, ..., 0] == 200).all()
    assert out.segmentation is not None
    assert out.segmentation[0].tolist() == [[26, 26, 27, 27]] * 2 + [[30, 30, 31, 31]] * 2


def test_evidence_is_the_weighted_mean_of_its_observations() -> None:
    e = Evidence()
    assert e.value == 0.0
    e.add(0.5, 0.9)
    e.add(0.2, 0.4)
    assert e.value == pytest.approx((0.5 * 0.9 + 0.2 * 0.4) / 0.7)  # 0.757
    assert (e.count, e.weight) == (2, pytest.approx(0.7))
    with pytest.raises(ConfigError, match="score in"):
        e.add(1.0, 1.5)


def test_observe_fuses_views_and_crops_weighted_by_visibility_and_range() -> None:
    obs = observation()
    obs.views.rgb[0, 100:130, 100:130, 0] = 255  # a red target in the front view's centre
    # target points 1 m ahead (within close_range), around the image centre
    pts = np.array([[1.0, y, z] for y in (-0.05, 0.05) for z in (1.25, 1.35)])
    ver = Verifier(VerifyConfig(close_range=1.5))
    ver.hold(pts)
    scorer = CropScorer()
    full = np.array([0.6, 0.1, 0.0, 0.1])
    data = ver.observe(obs, full, "water the plant", scorer, CAM)
    assert data["verify_weights"] == [1.0, 0.0, 0.0, 0.0]  # seen whole, only from the front
    crop = data["verify_crop_scores"]
    assert len(crop) == 1 and crop[0] > 0.1  # the crop shows mostly the red square
    assert ver.evidence.value == pytest.approx((0.6 + crop[0]) / 2.0)
    # 3 m away it counts (1.5 / 3)^2 = 1/4 as much
    ver2 = Verifier(VerifyConfig(close_range=1.5, look_closer=False))
    ver2.hold(pts + np.array([2.0, 0.0, 0.0]))
    ver2.observe(obs, full, "water the plant", scorer, CAM)
    assert ver2.evidence.weight == pytest.approx(0.25)
    assert ver2.evidence.value == pytest.approx(0.6)


def test_holding_the_same_target_keeps_its_evidence_and_rejection_is_remembered() -> None:
    ver = Verifier()
    pts = np.array([[1.0, 0.0, 1.3], [1.0, 0.1, 1.3]])
    ver.hold(pts)
    ver.evidence.add(1.0, 0.8)
    ver.hold(pts + 0.1)  # seen again while held
    assert ver.evidence.value == pytest.approx(0.8)
    ver.hold(pts + np.array([2.0, 0.0, 0.0]))  # 2 m away: another target, its own evidence
    assert ver.evidence.weight == 0.0
    ver.evidence.add(1.0, 0.8)
    ver.reject()
    assert ver.points is None and ver.evidence.weight == 0.0
    assert ver.was_rejected(np.array([[3.5, 0.0, 0.0]]))  # 0.45 m from the rejected centre
    assert not ver.was_rejected(np.array([[1.0, 0.0, 0.0]]))
    assert ver.take(np.array([[3.2, 0.0, 1.0]])) is None  # near it: not taken again
    assert ver.take(np.array([[1.0, 0.0, 1.0]])).tolist() == [[1.0, 0.0]]
    with pytest.raises(ConfigError, match=r"candidate points must be \(N > 0, 3\)"):
        ver.hold(np.zeros((0, 3)))
    with pytest.raises(ConfigError, match="no candidate held"):
        Verifier().observe(observation(), np.zeros(4), "x", CropScorer(), CAM)


def test_localize_takes_the_middle_of_the_best_scoring_crop_without_what_stands_near() -> None:
    obs = observation(depth=2.0)
    obs.views.rgb[0, :, 180:, 0] = 255  # something red at the right edge of the front view
    obs.views.depth[0, :, 112:128] = 0.6  # something near, at the left of the crop's middle
    pts = localize(obs, 0, "water the plant", CropScorer(), CAM, stride=4)
    # the right crop, columns 56-224 of three 168 px crops at 0, 28, 56; its middle third,
    # columns 112-168, every 4th: at 2 m, 2 * (111.5 - c) / 112 m left of the axis; the
    # points 0.6 m ahead (columns 112-124) lie 1.4 m from the median (2 m ahead): dropped
    assert len(pts) and np.allclose(pts[:, 0], 2.0)
    assert pts[:, 1].max() == pytest.approx(2 * (111.5 - 128) / 112)
    assert pts[:, 1].min() == pytest.approx(2 * (111.5 - 164) / 112)
    assert (pts[:, 2] > CAM.obstacle_height).all()
    assert np.linalg.norm(pts[:, :2] - np.median(pts[:, :2], axis=0), axis=1).max() <= 0.75


def test_config_errors_name_the_value() -> None:
    with pytest.raises(ConfigError, match="close_range must be > 0 m, got 0"):
        VerifyConfig(close_range=0)
    with pytest.raises(ConfigError, match=r"need min_crop in \(0, 1\]"):
        VerifyConfig(min_crop=0.0)
