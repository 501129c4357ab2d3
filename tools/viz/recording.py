"""Rerun recordings of episodes: the only module of clipnav that imports ``rerun``.

A :class:`RerunObserver` writes one ``.rrd`` file per episode, with no viewer running,
through its own ``rr.RecordingStream`` (never the global one), and sends a blueprint with
it so the file opens laid out. Timelines:

- ``step`` (sequence): tick ``k`` holds what decision ``k`` saw (pose, images) and chose
  (scores, text, waypoint); tick ``N`` (the number of decisions) is the end: final pose,
  stop reason, metrics.
- ``sim_time`` (duration, simulated seconds since reset): the same data, plus the robot's
  transform at every trajectory sample of every step.

The entity paths and the viewer layout are in :mod:`tools.viz.blueprint`; the scene,
robot and map logged once per episode in :mod:`tools.viz.scene_mesh`.
"""

from __future__ import annotations

import math
import re
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
from clipnav.navigator.base import NavigatorMaps
from clipnav.sim.errors import ConfigError
from clipnav.sim.output import check_writable
from clipnav.sim.robot import CAMERA_NAMES
from clipnav.sim.scene import Scene
from clipnav.tools.episodes.episode import Episode, SceneJob
from clipnav.tools.evaluation.runner import EpisodeResult, StepObserver
from clipnav.tools.results.decisions import describe_decision
from clipnav.tools.viz.blueprint import (
    APPLICATION_ID,
    FRONTIER,
    SIM_TIME,
    STEP,
    TRAJECTORY,
    VIEW_COLORS,
    WAYPOINT,
    blueprint,
)
from clipnav.tools.viz.scene_mesh import MapFrame, lift, log_map, log_robot, log_world, yaw_quat

if TYPE_CHECKING:
    from clipnav.sim.env import NavEnv

MIN_SPACING = 0.05
"""Logged trajectory polylines keep points at least this far apart, metres."""
MIN_SAMPLE_DT = 1.0 / 30.0
"""At most one robot transform per this many simulated seconds on ``sim_time``."""
_BATCHER = rr.ChunkBatcherConfig(flush_tick=10.0, flush_num_bytes=4 << 20)
"""Fewer, larger chunks: the default 0.2 s tick doubles a slow (CLIP) run's file size."""


def episode_file(directory: Path, episode: Episode) -> Path:
    """``DIR/<scene>__<episode_id>.rrd``; characters outside ``[A-Za-z0-9._-]`` become ``_``."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", f"{episode.scene}__{episode.id}")
    return Path(directory) / f"{name}.rrd"


@dataclass(frozen=True)
class ObserverFactory:
    """Makes the :class:`RerunObserver` of an episode, writing :func:`episode_file`
    (a plain object rather than a closure, so it pickles for process pools)."""

    directory: Path

    def __call__(self, episode: Episode) -> RerunObserver:
        self.directory.mkdir(parents=True, exist_ok=True)  # at the first episode
        return RerunObserver(episode_file(self.directory, episode))


def observer_factory(directory: Path, jobs: Sequence[SceneJob] = ()) -> ObserverFactory:
    """For ``evaluate(observer_for=...)``: one recording per episode in ``directory``.

    ``jobs`` (``SceneJob``s) are checked for episodes that would share a file, and
    ``directory`` for being one that can be made (nothing is written until the first
    episode); each observer takes its scene from the env at reset."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ConfigError(f"--rerun-dir {directory} is a file; give a directory for recordings")
    check_writable(directory, "--rerun-dir")
    owners: dict[Path, str] = {}
    for job in jobs:
        for e in job.episodes:
            path, who = episode_file(directory, e), f"{e.scene}/{e.id}"
            if owners.setdefault(path, who) != who:
                raise ConfigError(f"episodes {owners[path]!r} and {who!r} would both write {path}")
            check_writable(path, "--rerun-dir")
    return ObserverFactory(directory)


class RerunObserver(StepObserver):
    """Records one episode to ``path`` (``.rrd``); the layout is in the module docstring.

    scene: the loaded scene; default ``env.scene`` at reset. jpeg_quality: 1-100, or None
    for raw RGB (about 7x larger files). depth: also log depth as uint16 millimetres
    (100 kB per camera per step at 224x224 before the file's LZ4 compression; the env
    must render depth, ``RobotConfig(depth=True)``). A new ``on_reset`` starts a new file.
    """

    def __init__(
        self,
        path: Path,
        scene: Scene | None = None,
        *,
        jpeg_quality: int | None = 85,
        depth: bool = False,
    ) -> None:
        if jpeg_quality is not None and not (
            isinstance(jpeg_quality, int) and 1 <= jpeg_quality <= 100
        ):
            raise ConfigError(
                f"jpeg_quality must be an int in [1, 100] or None, got {jpeg_quality!r}"
            )
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise ConfigError(f"a Rerun recording is an .rrd file, got {str(self.path)!r}")
        self.scene = scene
        self.jpeg_quality = jpeg_quality
        self.depth = depth
        self._rec: rr.RecordingStream | None = None
        self._map: MapFrame | None = None
        self._decisions = 0
        self._interval = 0.1
        self._sim_time = 0.0
        self._yaw = 0.0
        self._keyphrase: str | None = None
        self._backtracks = 0

    # ---- StepObserver

    wants_maps = True

    def on_reset(self, env: NavEnv, episode: Episode, obs: Any) -> None:
        self.close()
        scene = self.scene if self.scene is not None else env.scene
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4(), batcher_config=_BATCHER)
        if not rr.is_enabled(recording=rec):
            raise ConfigError(
                "Rerun is disabled (RERUN=off in the environment); unset it to record"
            )
        rec.set_log_time_enabled(False)
        rec.save(self.path, default_blueprint=blueprint())
        rec.send_recording_name(f"{episode.scene} / {episode.id}")
        self._rec, self._map = rec, MapFrame(env.navmap)
        self._interval = float(env.config.control.sample_interval)
        self._decisions, self._keyphrase, self._backtracks = 0, None, 0
        log_world(rec, scene, episode)
        log_map(rec, self._map, scene, episode)
        log_robot(rec, env.model, obs.views.rgb.shape[2], obs.views.rgb.shape[1])
        for name, color in zip(CAMERA_NAMES, VIEW_COLORS, strict=True):
            rec.log(
                f"scores/kgs/{name}",
                rr.SeriesLines(colors=[color], names=[f"KGS {name}"]),
                static=True,
            )
        self._set_time(0, 0.0)
        rec.log("log/instruction", rr.TextLog(episode.instruction, level="INFO"))
        self._log_state(env, obs)

    def on_decision(
        self, env: NavEnv, decision: dict[str, Any], obs: Any, info: dict[str, Any]
    ) -> None:
        rec = self._require()
        k, self._decisions = self._decisions, self._decisions + 1
        self._set_time(k, self._sim_time)
        self._log_decision(rec, decision)
        maps = info.get("maps")
        if isinstance(maps, NavigatorMaps):
            self._log_maps(rec, maps)
        if "trajectory" not in info:  # STOP: nothing moved, the observation is the same
            return
        start = self._sim_time
        end = float(info.get("total_sim_time", start + float(info.get("sim_time", 0.0))))
        yaws = (self._yaw, env.pose.yaw)
        times, poses = segment_poses(info, start, end, self._interval, yaws)
        if len(times):
            half = poses[:, 2] / 2.0
            zero = np.zeros_like(half)
            rec.send_columns(
                "world/robot",
                indexes=[rr.TimeColumn(SIM_TIME, duration=times)],
                columns=rr.Transform3D.columns(
                    translation=np.stack([poses[:, 0], poses[:, 1], zero], axis=1),
                    quaternion=np.stack([zero, zero, np.sin(half), np.cos(half)], axis=1),
                ),
            )
        self._set_time(k + 1, end)
        self._log_state(env, obs)

    def on_end(self, env: NavEnv, result: EpisodeResult) -> None:
        rec = self._require()
        self._set_time(self._decisions, self._sim_time)
        text = f"{result.navigator}: episode ended: {result.stop_reason}"
        rec.log("log/stop", rr.TextLog(text, level="INFO"))
        text = "  ".join(f"{k}={v:.3f}" for k, v in result.metrics.items())
        rec.log("log/metrics", rr.TextLog(text, level="INFO"))
        for name, value in result.metrics.items():
            rec.log(f"metrics/{name}", rr.Scalars(float(value)))
        self.close()

    def on_abort(self, env: NavEnv, error: BaseException) -> None:
        """The episode raised: log the error at the current step and finish the file.
        (Not part of ``StepObserver`` yet; without it the file is finished when the
        observer is garbage-collected.)"""
        if self._rec is not None:
            text = f"episode failed: {type(error).__name__}: {error}"
            self._rec.log("log/stop", rr.TextLog(text, level="ERROR"))
        self.close()

    def close(self) -> None:
        """Flush and finish the file. ``on_end`` calls it; call it when an episode fails."""
        if self._rec is not None:
            rec, self._rec = self._rec, None
            rec.flush()
            rec.disconnect()

    # ---- per step

    def _require(self) -> rr.RecordingStream:
        if self._rec is None:
            raise ConfigError("RerunObserver: on_reset must come before on_decision and on_end")
        return self._rec

    def _set_time(self, step: int, sim_time: float) -> None:
        """Both timelines, once per step; ``sim_time`` in seconds since reset."""
        rec = self._require()
        rec.set_time(STEP, sequence=step)
        rec.set_time(SIM_TIME, duration=sim_time)
        self._sim_time = sim_time

    def _log_state(self, env: NavEnv, obs: Any) -> None:
        """Robot transform, camera images and the trajectory so far."""
        rec, frame, pose = self._require(), self._map, env.pose
        assert frame is not None
        rec.log("world/robot", _yaw_transform(pose.x, pose.y, pose.yaw))
        self._yaw = pose.yaw
        views = obs.views  # rgb (4, H, W, 3) uint8; depth (4, H, W) float32 metres or None
        for i, name in enumerate(CAMERA_NAMES):
            raw = rr.Image(views.rgb[i])
            q = self.jpeg_quality
            rec.log(f"world/robot/cam_{name}/image", raw if q is None else raw.compress(q))
            if self.depth and views.depth is not None:
                mm = np.clip(np.rint(views.depth[i] * 1000.0), 0, 65535).astype(np.uint16)
                rec.log(f"world/robot/cam_{name}/depth", rr.DepthImage(mm, meter=1000.0))
        traj = thin_polyline(np.asarray(env.trajectory, dtype=np.float64))
        strip3d = rr.LineStrips3D([lift(traj, 0.02)], colors=[TRAJECTORY], radii=0.02)
        rec.log("world/trajectory", strip3d)
        rec.log("map/trajectory", rr.LineStrips2D([frame.pixels(traj)], colors=[TRAJECTORY]))
        here = frame.pixels(np.array([[pose.x, pose.y]]))
        ahead = (0.5 / frame.resolution) * np.array([[math.cos(pose.yaw), -math.sin(pose.yaw)]])
        rec.log("map/robot", rr.Points2D(here, colors=[TRAJECTORY], radii=3.0))
        rec.log("map/heading", rr.Arrows2D(origins=here, vectors=ahead, colors=[TRAJECTORY]))

    def _log_maps(self, rec: rr.RecordingStream, maps: NavigatorMaps) -> None:
        """The value map over explored cells (viridis, unexplored transparent) and the
        frontiers labelled with their utility, on the map view."""
        assert self._map is not None
        rec.log("map/value", rr.Image(value_rgba(maps), draw_order=-5.0))
        if len(maps.frontiers):
            labels = [f"{u:.2f}" for u in maps.utilities]
            points = rr.Points2D(
                self._map.pixels(maps.frontiers), colors=[FRONTIER], radii=3.0, labels=labels
            )
            rec.log("map/frontiers", points)
        else:
            rec.log("map/frontiers", rr.Clear(recursive=False))

    def _log_decision(self, rec: rr.RecordingStream, d: dict[str, Any]) -> None:
        """Scores, text and the chosen waypoint of one decision record."""
        for name, value in zip(CAMERA_NAMES, d.get("kgs") or (), strict=False):
            rec.log(f"scores/kgs/{name}", rr.Scalars(float(value)))
        for key, path in (("ac_score", "scores/ac"), ("sgs", "scores/sgs")):
            if d.get(key) is not None:
                rec.log(path, rr.Scalars(float(d[key])))
        phrase = d.get("keyphrase")
        if phrase is not None and phrase != self._keyphrase:
            text = f"keyphrase {d.get('keyphrase_index')}: {phrase}"
            rec.log("log/keyphrase", rr.TextLog(text, level="INFO"))
            self._keyphrase = phrase
        rec.log("log/decision", rr.TextLog(describe_decision(d), level="DEBUG"))
        backtracks = int(d.get("backtracks") or 0)
        # once per backtrack, not at every leg of the drive back
        if backtracks > self._backtracks or (d.get("action") == "backtrack" and not backtracks):
            rec.log("log/backtrack", rr.TextLog(f"backtrack {backtracks}", level="WARN"))
            self._backtracks = max(self._backtracks, backtracks)
        if d.get("stop_reason"):
            rec.log("log/stop", rr.TextLog(f"STOP: {d['stop_reason']}", level="INFO"))
        if d.get("waypoint") is None:
            rec.log("world/waypoint", rr.Clear(recursive=False))
            rec.log("map/waypoint", rr.Clear(recursive=False))
            return
        assert self._map is not None
        xy = np.asarray(d["waypoint"], dtype=np.float64).reshape(1, 2)
        rec.log("world/waypoint", rr.Points3D(lift(xy, 0.05), colors=[WAYPOINT], radii=0.08))
        rec.log("map/waypoint", rr.Points2D(self._map.pixels(xy), colors=[WAYPOINT], radii=3.0))


# ---- pure helpers


def value_rgba(maps: NavigatorMaps) -> np.ndarray:
    """(H, W, 4) uint8 image of ``maps.value`` (viridis), top row = largest y; cells not
    yet explored are transparent."""
    from matplotlib import colormaps

    rgba = (colormaps["viridis"](np.clip(maps.value, 0.0, 1.0)) * 255).astype(np.uint8)
    rgba[..., 3] = np.where(maps.explored, 170, 0)
    return np.ascontiguousarray(rgba[::-1])


def segment_poses(
    info: dict[str, Any],
    start: float,
    end: float,
    interval: float,
    yaws: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Times (T,) s since reset and poses (T, 3) (x, y metres, yaw rad) of one step.

    ``info["trajectory"]`` is (K, 2) positions as ``sim.control`` samples them: the first
    at ``start``, one every ``interval`` seconds while driving, the last at ``end``.
    ``info["trajectory_time"]`` / ``info["trajectory_yaw"]`` (K,) are used when present.
    Otherwise yaw is ``yaws[0]`` first, ``yaws[1]`` last and in between the direction of
    motion from the previous sample where it moved more than 1 cm (the base only drives
    forwards), held where it did not (turning in place). Samples
    closer than :data:`MIN_SAMPLE_DT` to the previous kept one are dropped (not the last).
    """
    seg = np.asarray(info["trajectory"], dtype=np.float64).reshape(-1, 2)
    n = len(seg)
    if n == 0:
        return np.zeros(0), np.zeros((0, 3))
    if "trajectory_time" in info:
        times = np.asarray(info["trajectory_time"], dtype=np.float64).reshape(n)
    else:
        times = np.minimum(start + interval * np.arange(n), end)
        times[-1] = end
    if "trajectory_yaw" in info:
        yaw = np.asarray(info["trajectory_yaw"], dtype=np.float64).reshape(n)
    else:
        step = np.diff(seg, axis=0)
        moving = np.flatnonzero(np.hypot(step[:, 0], step[:, 1]) > 0.01)
        heading = np.zeros(n)
        heading[moving + 1] = np.arctan2(step[moving, 1], step[moving, 0])
        heading[0], heading[-1] = yaws
        known = np.zeros(n, dtype=np.int64)
        known[moving + 1] = moving + 1
        known[-1] = n - 1
        yaw = heading[np.maximum.accumulate(known)]  # the last heading known at each sample
    keep = [0]
    for i in range(1, n):
        if times[i] - times[keep[-1]] >= MIN_SAMPLE_DT or i == n - 1:
            keep.append(i)
    return times[keep], np.column_stack([seg[keep], yaw[keep]])


def thin_polyline(points: np.ndarray, spacing: float = MIN_SPACING) -> np.ndarray:
    """(N, 2) -> (M, 2): the first point, each point at least ``spacing`` metres from the
    last kept one, and the last point."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) <= 2:
        return pts
    keep = [0]
    for i in range(1, len(pts) - 1):
        if math.dist(pts[i], pts[keep[-1]]) >= spacing:
            keep.append(i)
    return pts[[*keep, len(pts) - 1]]


def _yaw_transform(x: float, y: float, yaw: float) -> rr.Transform3D:
    return rr.Transform3D(translation=[x, y, 0.0], quaternion=rr.Quaternion(xyzw=yaw_quat(yaw)))
