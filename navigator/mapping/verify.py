"""Verify before stopping: fuse the activity's evidence about one candidate target over
views and decisions, look closer at it, and stop only when the fused evidence passes a
calibrated threshold.

A grounder that is right most of the time is still wrong on single frames, and one frame
should neither stop an episode nor send the robot away from its goal. Once a candidate
target is held (its 3-D points, from the view that grounded the activity), every decision
adds what each camera sees of it:

- a view shows the candidate with visibility ``a_v``: the share of the candidate's points
  that project into the image in front of the depth there (not hidden behind a wall or
  furniture; ``occlusion_tolerance`` metres of slack);
- it counts with weight ``w_v = a_v * min(1, (close_range / r_v)^2)``, ``r_v`` metres from
  the robot to the points' centroid: a look from close by outweighs a glance across a room;
- with ``look_closer`` the square crop of that view around the projected points (enlarged
  by ``crop_margin``, at least ``min_crop`` of the image side) is scored as well, as a
  second observation of the same weight: a small object fills the crop.

The fused evidence is the weighted mean over every observation since the candidate was
found, as the value map fuses scores per cell by confidence,

    E = sum_i w_i x_i / sum_i w_i,

``x_i`` the activity's score of a view or a crop. On arrival (the approach has no closer
cell to drive to) the robot stops when ``E >= stop_threshold``; otherwise the candidate is
rejected (no new candidate within ``reject_radius`` of it is taken) and exploration goes
on. ``stop_threshold`` is chosen per grounder on the calibration scenes, never on the
benchmark (``clipnav stop-calibrate``: a run that never stops, ``never_stop``, records
every arrival's evidence, and the threshold with the most simulated successes wins).

For a scorer that cannot say which pixels ground a phrase, :func:`localize` picks, of
``LOCALIZE_CROPS`` overlapping square crops across the grounding view, the one that scores
the activity highest; the candidate's points are the depth points above the floor in the
middle third of that crop's columns, within ``LOCALIZE_RADIUS`` of their median: the robot
approaches what the grounder saw, not the nearest thing at the crop's edge (with every
point of the crop, 92 of 128 arrivals on the calibration scenes came at the decision that
found the candidate, beside whatever stood nearest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from clipnav.navigator.mapping.approach import grounded_points_3d
from clipnav.navigator.mapping.projection import CameraModel, back_project, view_heading
from clipnav.navigator.scorers.base import GroundingScorer, PixelGrounder
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.types import Observation, Views

LOCALIZE_CROPS = 3
"""Square crops across a view that :func:`localize` compares (overlapping by half)."""
LOCALIZE_RADIUS = 0.75
"""Metres: the candidate's points lie within this of their median (x, y)."""


@dataclass(frozen=True)
class VerifyConfig:
    """How a candidate target is verified (see the module docstring).

    close_range: metres within which a view counts fully. look_closer: also score a crop
    around the candidate. crop_margin: the crop's enlargement of the points' box
    (fraction of its side). min_crop: the crop's least side (fraction of the image side).
    occlusion_tolerance: metres a point may lie behind the depth image and still count as
    seen. reject_radius: metres around a rejected candidate where none is taken again.
    same_radius: metres between candidate centres that still count as one target (its
    evidence kept). max_points: candidate points kept (evenly subsampled) for visibility.
    """

    close_range: float = 1.5
    look_closer: bool = True
    crop_margin: float = 0.25
    min_crop: float = 0.33
    occlusion_tolerance: float = 0.3
    reject_radius: float = 1.0
    same_radius: float = 1.5
    max_points: int = 256

    def __post_init__(self) -> None:
        for name in ("close_range", "occlusion_tolerance", "reject_radius", "same_radius"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0 m, got {getattr(self, name)}")
        if not 0.0 < self.min_crop <= 1.0 or self.crop_margin < 0:
            raise ConfigError(
                f"need min_crop in (0, 1] and crop_margin >= 0, got {self.min_crop}, "
                f"{self.crop_margin}"
            )
        if self.max_points < 1:
            raise ConfigError(f"max_points must be >= 1, got {self.max_points}")


def project(
    points: np.ndarray, pose: Pose2D, view: int, camera: CameraModel, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cols, rows, forward) of world points (N, 3) metres in camera ``view``: pixel
    coordinates (float, pixel centres at +0.5, as :func:`back_project` reads them) and
    the depth along the optical axis (metres; <= 0 behind the camera)."""
    heading = view_heading(pose, view)
    fwd = np.array([math.cos(heading), math.sin(heading)])
    right = np.array([math.sin(heading), -math.cos(heading)])
    rel = points[:, :2] - pose.xy[None, :]
    forward = rel @ fwd
    f = camera.focal(width)
    safe = np.where(forward > 1e-6, forward, np.nan)
    cols = width / 2.0 + f * (rel @ right) / safe
    rows = height / 2.0 - f * (points[:, 2] - camera.height) / safe
    return cols, rows, forward


def visible(
    points: np.ndarray,
    depth: np.ndarray,
    pose: Pose2D,
    view: int,
    camera: CameraModel,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mask (N,), cols, rows) of the ``points`` (N, 3) that view ``view`` with depth
    image ``depth`` (H, W) metres shows: in the image, in front of the camera and no more
    than ``tolerance`` metres behind the depth at their pixel."""
    h, w = depth.shape
    cols, rows, forward = project(points, pose, view, camera, w, h)
    inside = (forward > 0.05) & (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    mask = np.zeros(len(points), dtype=bool)
    idx = np.flatnonzero(inside)
    if len(idx):
        r, c = rows[idx].astype(np.int64), cols[idx].astype(np.int64)
        mask[idx] = forward[idx] <= depth[r, c] + tolerance
    return mask, cols, rows


def crop_box(
    cols: np.ndarray, rows: np.ndarray, width: int, height: int, margin: float, min_side: float
) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) pixel bounds of the square crop around pixel positions
    ``cols``, ``rows``: their box enlarged by ``margin`` of its side, at least
    ``min_side`` of the image's shorter side, moved inside the image."""
    side_px = min(width, height)
    span = max(float(np.ptp(cols)), float(np.ptp(rows)), 1.0)
    side = int(round(min(side_px, max(span * (1.0 + margin), min_side * side_px))))
    cc, cr = float(np.mean([cols.min(), cols.max()])), float(np.mean([rows.min(), rows.max()]))
    left = int(round(cc - side / 2.0))
    top = int(round(cr - side / 2.0))
    left = min(max(left, 0), width - side)
    top = min(max(top, 0), height - side)
    return top, top + side, left, left + side


def crop_views(views: Views, crops: list[tuple[int, tuple[int, int, int, int]]]) -> Views:
    """Views of the ``crops`` ((view, (top, bottom, left, right))), each resized to the
    views' (H, W) by nearest neighbour (so segmentation ids stay ids)."""
    _, h, w, _ = views.rgb.shape
    rgb, seg = [], []
    for view, (t, b, left, right) in crops:
        rows = t + (np.arange(h) * (b - t)) // h
        cols = left + (np.arange(w) * (right - left)) // w
        rgb.append(views.rgb[view][np.ix_(rows, cols)])
        if views.segmentation is not None:
            seg.append(views.segmentation[view][np.ix_(rows, cols)])
    return Views(rgb=np.stack(rgb), segmentation=np.stack(seg) if seg else None)


def localize(
    obs: Observation,
    view: int,
    phrase: str,
    scorer: GroundingScorer,
    camera: CameraModel,
    stride: int,
) -> np.ndarray:
    """(N, 3) world points (metres) of what grounds ``phrase`` in ``view``: a pixel
    grounder's pixels (:func:`~navigator.mapping.approach.grounded_points_3d`); for other
    scorers the depth points above the floor in the middle third of the columns of the
    best-scoring of ``LOCALIZE_CROPS`` square crops across the view (all of that band where
    none stands above the floor), those within ``LOCALIZE_RADIUS`` of their median."""
    if isinstance(scorer, PixelGrounder):
        return grounded_points_3d(obs, view, phrase, scorer, camera, stride)
    depth = obs.views.depth
    if depth is None:
        raise ConfigError("verification needs views.depth; render with depth=True")
    h, w = depth[view].shape
    side = min(h, w) // 2 + min(h, w) // 4  # three crops overlapping by half
    lefts = np.linspace(0, w - side, LOCALIZE_CROPS).round().astype(int)
    top = h - side  # the lower part: what stands on the floor
    boxes = [(view, (top, h, int(c), int(c) + side)) for c in lefts]
    scores = scorer.score(crop_views(obs.views, boxes), [phrase])[:, 0]
    _, (t, b, left, right) = boxes[int(np.argmax(scores))]
    third = (right - left) // 3
    left, right = left + third, right - third  # the crop's middle third of columns
    pts = back_project(depth[view], obs.pose, view, camera, stride)  # (H', W', 3)
    rr = np.arange(0, h, stride)
    cc = np.arange(0, w, stride)
    box = ((rr >= t) & (rr < b))[:, None] & ((cc >= left) & (cc < right))[None, :]
    keep = box & (pts[..., 2] > camera.obstacle_height)
    points = pts[keep if keep.any() else box]
    if not len(points):
        return points
    near = np.linalg.norm(points[:, :2] - np.median(points[:, :2], axis=0), axis=1)
    close = near <= LOCALIZE_RADIUS
    return points[close] if close.any() else points


def candidate_points(
    obs: Observation,
    view: int,
    phrase: str,
    scorer: GroundingScorer,
    camera: CameraModel,
    stride: int,
    landmark: str | None = None,
) -> np.ndarray:
    """(N, 3) points of a candidate target for ``phrase`` in ``view``: a pixel grounder's
    (near ``landmark`` when given), else :func:`localize`'s."""
    if isinstance(scorer, PixelGrounder):
        return grounded_points_3d(obs, view, phrase, scorer, camera, stride, landmark)
    return localize(obs, view, phrase, scorer, camera, stride)


@dataclass
class Evidence:
    """Weighted observations of one candidate; ``value`` is their weighted mean (0 with
    no weight yet)."""

    weight: float = 0.0
    total: float = 0.0
    count: int = 0

    def add(self, weight: float, score: float) -> None:
        if weight < 0 or not 0.0 <= score <= 1.0:
            raise ConfigError(f"need weight >= 0 and score in [0, 1], got {weight}, {score}")
        self.weight += weight
        self.total += weight * score
        self.count += 1

    @property
    def value(self) -> float:
        return self.total / self.weight if self.weight > 0 else 0.0


@dataclass
class Verifier:
    """The candidate being verified, its evidence, and the rejected candidates."""

    config: VerifyConfig = field(default_factory=VerifyConfig)
    points: np.ndarray | None = None  # (N, 3) metres
    evidence: Evidence = field(default_factory=Evidence)
    rejected: list[np.ndarray] = field(default_factory=list)  # (2,) centres, metres

    def hold(self, points: np.ndarray) -> None:
        """Take ``points`` (N, 3) as the candidate (its evidence kept when the one held
        lies within ``same_radius``: the same target seen again)."""
        if points.ndim != 2 or points.shape[1] != 3 or not len(points):
            raise ConfigError(f"candidate points must be (N > 0, 3), got {points.shape}")
        step = max(1, int(math.ceil(len(points) / self.config.max_points)))
        if self.points is None or (
            np.linalg.norm(points[:, :2].mean(axis=0) - self.points[:, :2].mean(axis=0))
            > self.config.same_radius
        ):
            self.evidence = Evidence()
        self.points = points[::step]

    def take(self, points: np.ndarray) -> np.ndarray | None:
        """Hold ``points`` (N, 3) unless empty or near a rejected candidate; their XY
        (N, 2) metres, or None."""
        if not len(points) or self.was_rejected(points):
            return None
        self.hold(points)
        return points[:, :2]

    def was_rejected(self, points: np.ndarray) -> bool:
        centre = points[:, :2].mean(axis=0)
        r = self.config.reject_radius
        return any(float(np.linalg.norm(centre - c)) < r for c in self.rejected)

    def reject(self) -> None:
        """Drop the candidate and remember where it was."""
        if self.points is not None:
            self.rejected.append(self.points[:, :2].mean(axis=0))
        self.points = None
        self.evidence = Evidence()

    def drop(self) -> None:
        """Drop the candidate without rejecting it (the episode's phase moved on)."""
        self.points = None
        self.evidence = Evidence()

    def observe(
        self,
        obs: Observation,
        scores: np.ndarray,
        phrase: str,
        scorer: GroundingScorer,
        camera: CameraModel,
    ) -> dict[str, Any]:
        """Add this decision's observations of the candidate: the views' activity
        ``scores`` (n_views,) and, with ``look_closer``, their crops' (scored here).
        Returns the record's fields."""
        if self.points is None:
            raise ConfigError("no candidate held; call hold(points) first")
        depth = obs.views.depth
        if depth is None:
            raise ConfigError("verification needs views.depth; render with depth=True")
        cfg = self.config
        h, w = depth.shape[1:]
        dist = float(np.linalg.norm(self.points[:, :2].mean(axis=0) - obs.pose.xy))
        reach = min(1.0, (cfg.close_range / max(dist, 1e-6)) ** 2)
        weights, crops = [], []
        for v in range(len(depth)):
            mask, cols, rows = visible(
                self.points, depth[v], obs.pose, v, camera, cfg.occlusion_tolerance
            )
            a = float(mask.mean())
            weights.append(a * reach)
            if a > 0 and cfg.look_closer:
                box = crop_box(cols[mask], rows[mask], w, h, cfg.crop_margin, cfg.min_crop)
                crops.append((v, box))
        for v, wt in enumerate(weights):
            if wt > 0:
                self.evidence.add(wt, float(scores[v]))
        crop_scores = (
            scorer.score(crop_views(obs.views, crops), [phrase])[:, 0] if crops else np.zeros(0)
        )
        for (v, _), s in zip(crops, crop_scores, strict=True):
            self.evidence.add(weights[v], float(s))
        return {
            "verify_distance": dist,
            "verify_weights": [round(x, 4) for x in weights],
            "verify_crop_scores": [float(s) for s in crop_scores],
            "evidence": self.evidence.value,
            "evidence_weight": self.evidence.weight,
        }
