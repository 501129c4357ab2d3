"""Rerun recordings: record short episodes in a tiny scene, read them back with rerun's
own reader (``rerun.chunk.RrdReader``) and compare with what the run returned."""

from __future__ import annotations

import io
import math
import os
import pickle
import sys
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr
from clipnav.navigator.base import Decision, NavContext
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.robot import CAMERA_NAMES, CAMERA_YAW_OFFSETS, RobotConfig
from clipnav.sim.scene import Room, SceneMeta, SceneObject, load_scene, write_scene_dir
from clipnav.sim.types import STOP, Observation, Waypoint
from clipnav.tools.episodes.episode import Episode, Goal, SceneJob
from clipnav.tools.evaluation.runner import EpisodeResult, run_episode
from clipnav.tools.evaluation.success import SuccessChecker
from clipnav.tools.results.decisions import describe_decision
from clipnav.tools.viz import replay as replay_mod
from clipnav.tools.viz.recording import (
    RerunObserver,
    episode_file,
    observer_factory,
    segment_poses,
    thin_polyline,
)
from PIL import Image
from rerun.chunk import RrdReader

W, H = 64, 48  # non-square, so width and height cannot be swapped unnoticed

SCENE_XML = """<mujoco model="tiny">
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="room_1/floor" type="plane" size="3 3 0.1" rgba="0.8 0.7 0.6 1"/>
    <geom name="wall_1/n" type="box" pos="0 3 1" size="3 0.05 1" rgba="0.9 0.9 0.9 1"/>
    <geom name="wall_2/s" type="box" pos="0 -3 1" size="3 0.05 1" rgba="0.9 0.9 0.9 1"/>
    <geom name="wall_3/e" type="box" pos="3 0 1" size="0.05 3 1" rgba="0.9 0.9 0.9 1"/>
    <geom name="wall_4/w" type="box" pos="-3 0 1" size="0.05 3 1" rgba="0.9 0.9 0.9 1"/>
    <geom name="room_1/ceiling" type="box" pos="0 0 2.05" size="3 3 0.05" contype="0"
          conaffinity="0"/>
    <geom name="obj_1/body" type="box" pos="2 2 0.4" size="0.4 0.3 0.4" rgba="0.8 0.1 0.1 1"
          group="1"/>
    <geom name="obj_2/pot" type="cylinder" pos="-2 1.5 0.3" size="0.3 0.3"
          rgba="0.1 0.2 0.8 1" group="1"/>
  </worldbody>
  <include file="robot.xml"/>
</mujoco>
"""

META = SceneMeta(
    name="tiny",
    source="apartment",
    bounds=((-3.0, -3.0), (3.0, 3.0)),
    rooms=(Room("room_1", "living room", "living room", ((-3, -3), (3, -3), (3, 3), (-3, 3))),),
    objects=(
        SceneObject("obj_1", "sofa", "room_1", (2.0, 2.0, 0.4), (0.8, 0.6, 0.8)),
        SceneObject("obj_2", "plant", "room_1", (-2.0, 1.5, 0.3), (0.6, 0.6, 0.6)),
    ),
)


def make_episode(
    eid: str = "ep0", instruction: str = "go past the plant to the red sofa"
) -> Episode:
    goal = Goal("obj_1", "sofa", "room_1", (2.0, 2.0, 0.4), (0.8, 0.6, 0.8), 0.0, 1.0, (1.2, 1.2))
    return Episode(
        id=eid,
        scene="tiny",
        split="val",
        instruction=instruction,
        start=Pose2D(-1.0, -1.0, 0.3),
        goal=goal,
        reference_path=((-1.0, -1.0), (0.0, 0.0), (1.2, 1.2)),
        shortest_path_length=3.1,
    )


# (action, waypoint, data) per decision: two moves, a backtrack, then STOP.
SCRIPT: list[tuple[str, tuple[float, float] | None, dict[str, Any]]] = [
    ("waypoint", (0.0, -1.0), {"keyphrase_index": 0, "keyphrase": "the plant",
                               "kgs": [0.11, 0.52, 0.33, 0.74], "ac_score": 0.21,
                               "chosen_view": "right", "sgs": 0.74, "backtracks": 0}),
    ("waypoint", (0.5, 0.5), {"keyphrase_index": 1, "keyphrase": "the red sofa",
                              "kgs": [0.65, 0.12, 0.05, 0.31], "ac_score": 0.34,
                              "chosen_view": "front", "sgs": 0.695, "backtracks": 0}),
    ("backtrack", (0.0, -1.0), {"keyphrase_index": 1, "keyphrase": "the red sofa",
                                "kgs": [0.02, 0.03, 0.04, 0.01], "ac_score": 0.05,
                                "chosen_view": "back", "sgs": 0.2, "backtracks": 1}),
    ("stop", None, {"keyphrase_index": 1, "keyphrase": "the red sofa",
                    "kgs": [0.9, 0.1, 0.2, 0.3], "ac_score": 0.93, "chosen_view": "front",
                    "backtracks": 1}),
]  # fmt: skip


class ScriptedNavigator:
    """Plays SCRIPT: fixed waypoints and scores, whatever it sees."""

    name = "scripted"
    needs_segmentation = False
    needs_depth = False

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name}

    def reset(self, instruction: str, context: NavContext) -> None:
        self.k = 0

    def act(self, obs: Observation) -> tuple[Any, Decision]:
        action, wp, data = SCRIPT[self.k]
        pose = tuple(obs.pose.as_list())
        step, self.k = self.k, self.k + 1
        if action == "stop":
            return STOP, Decision(step, "stop", pose, stop_reason="activity_grounded", data=data)  # type: ignore[arg-type]
        return Waypoint(*wp), Decision(step, action, pose, waypoint=wp, data=dict(data))  # type: ignore[arg-type, misc]


# ---- reading recordings back


class Recording:
    """Rows of an .rrd file per entity path, as rerun's reader returns them."""

    def __init__(self, path: Path) -> None:
        self.reader = RrdReader(path)
        self.chunks: dict[str, list[Any]] = defaultdict(list)
        for chunk in self.reader.stream():
            self.chunks[chunk.entity_path].append(chunk)

    def entities(self) -> set[str]:
        return set(self.chunks)

    def rows(self, entity: str, component: str, timeline: str = "step") -> list[tuple[int, Any]]:
        """(time, value) of every row logged with ``timeline`` and ``component``, by time."""
        out = []
        for chunk in self.chunks[entity]:
            batch = chunk.to_record_batch()
            names = batch.schema.names
            if timeline not in names or component not in names:
                continue
            times = batch.column(timeline).cast("int64").to_pylist()
            values = batch.column(component).to_pylist()
            out += [
                (t, v)
                for t, v in zip(times, values, strict=True)
                if t is not None and v is not None
            ]
        return sorted(out, key=lambda tv: tv[0])

    def one(self, entity: str, component: str, timeline: str = "step") -> list[tuple[int, Any]]:
        """Like :meth:`rows` for components logged one value per row, unwrapped."""
        rows = self.rows(entity, component, timeline)
        assert all(len(v) == 1 for _, v in rows), (entity, component)
        return [(t, v[0]) for t, v in rows]

    def static(self, entity: str, component: str) -> Any:
        for chunk in self.chunks[entity]:
            batch = chunk.to_record_batch()
            if chunk.is_static and component in batch.schema.names:
                return batch.column(component).to_pylist()[-1]
        raise KeyError(f"{entity} has no static {component}")

    def steps(self) -> set[int]:
        found: set[int] = set()
        for chunks in self.chunks.values():
            for chunk in chunks:
                if "step" in chunk.timeline_names:
                    found.update(
                        v
                        for v in chunk.to_record_batch().column("step").to_pylist()
                        if v is not None
                    )
        return found


def rotate(q_xyzw: list[float], v: list[float]) -> list[float]:
    """Rotate ``v`` by a unit quaternion (x, y, z, w): v + 2w(u x v) + 2u x (u x v)."""
    u, w, vec = np.asarray(q_xyzw[:3]), q_xyzw[3], np.asarray(v)
    return (vec + 2 * w * np.cross(u, vec) + 2 * np.cross(u, np.cross(u, vec))).tolist()


def jpeg_size(blob: list[int] | bytes) -> tuple[int, int]:
    return Image.open(io.BytesIO(bytes(blob))).size


# ---- fixtures


@pytest.fixture(autouse=True)
def strict_rerun() -> Iterator[None]:
    """Logging mistakes raise instead of being logged as warnings."""
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[NavEnv]:
    robot = RobotConfig(width=W, height=H)
    directory = tmp_path_factory.mktemp("tiny")
    write_scene_dir(directory, SCENE_XML, META, robot)
    env = NavEnv(load_scene(directory, robot), EnvConfig(robot=robot))
    yield env
    env.close()


@pytest.fixture(scope="module")
def scripted(
    env: NavEnv, tmp_path_factory: pytest.TempPathFactory
) -> tuple[EpisodeResult, Recording, Path]:
    path = tmp_path_factory.mktemp("rrd") / "scripted.rrd"
    observer = RerunObserver(path, env.scene)
    result = run_episode(
        env,
        ScriptedNavigator(),
        make_episode(),
        SuccessChecker(env.scene, env.data),
        observer=observer,  # type: ignore[arg-type]
    )
    return result, Recording(path), path


# ---- the scripted episode


def test_entity_paths(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    _, rec, _ = scripted
    cams = [f"/world/robot/cam_{n}" for n in CAMERA_NAMES]
    expected = {
        "/world", "/world/robot", "/world/robot/body/cylinder", "/world/robot/body/box",
        *cams, *(f"{c}/image" for c in cams),
        "/world/scene/structure/box", "/world/scene/structure/plane", "/world/scene/ceiling/box",
        "/world/scene/furniture/box", "/world/scene/furniture/cylinder",
        "/world/objects", "/world/goal", "/world/goal/point", "/world/reference",
        "/world/trajectory", "/world/waypoint",
        "/map/occupancy", "/map/rooms", "/map/reference", "/map/goal", "/map/trajectory",
        "/map/waypoint", "/map/robot", "/map/heading",
        *(f"/scores/kgs/{n}" for n in CAMERA_NAMES), "/scores/ac", "/scores/sgs",
        "/log/instruction", "/log/keyphrase", "/log/decision", "/log/backtrack", "/log/stop",
        "/log/metrics", "/metrics/spl", "/metrics/success",
    }  # fmt: skip
    assert expected <= rec.entities()
    assert not any("depth" in e for e in rec.entities())


def test_step_timeline_and_images(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    result, rec, _ = scripted
    assert len(result.decisions) == 4
    assert rec.steps() == {0, 1, 2, 3, 4}  # one tick per decision, and the end
    for name in CAMERA_NAMES:
        images = rec.one(f"/world/robot/cam_{name}/image", "EncodedImage:blob")
        assert [t for t, _ in images] == [0, 1, 2, 3]  # the start and after each move
        assert {jpeg_size(blob) for _, blob in images} == {(W, H)}
        media = rec.one(f"/world/robot/cam_{name}/image", "EncodedImage:media_type")
        assert {m for _, m in media} == {"image/jpeg"}
        assert rec.static(f"/world/robot/cam_{name}", "Pinhole:resolution") == [[W, H]]
        # 90 deg horizontally: fx = fy = (W / 2) / tan(45 deg) = 32 px; centre (32, 24)
        [k] = rec.static(f"/world/robot/cam_{name}", "Pinhole:image_from_camera")
        assert k == pytest.approx([32, 0, 0, 0, 32, 0, 32, 24, 1], abs=1e-4)  # column-major
        mount = rec.static(f"/world/robot/cam_{name}", "Transform3D:translation")
        assert mount[0] == pytest.approx([0.0, 0.0, 1.3])
        # the camera looks down its -z: the view's yaw offset in the base frame
        [q] = rec.static(f"/world/robot/cam_{name}", "Transform3D:quaternion")
        offset = CAMERA_YAW_OFFSETS[CAMERA_NAMES.index(name)]
        assert rotate(q, [0.0, 0.0, -1.0]) == pytest.approx(
            [math.cos(offset), math.sin(offset), 0.0], abs=1e-6
        )


def test_scores_equal_the_decisions(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    result, rec, _ = scripted
    for i, name in enumerate(CAMERA_NAMES):
        logged = rec.one(f"/scores/kgs/{name}", "Scalars:scalars")
        assert logged == [(d["step"], d["kgs"][i]) for d in result.decisions]
    assert rec.one("/scores/ac", "Scalars:scalars") == [
        (d["step"], d["ac_score"]) for d in result.decisions
    ]
    assert rec.one("/scores/sgs", "Scalars:scalars") == [
        (d["step"], d["sgs"]) for d in result.decisions if "sgs" in d
    ]
    for name, value in result.metrics.items():
        assert rec.one(f"/metrics/{name}", "Scalars:scalars") == [(4, value)]


def test_robot_pose_per_step_is_the_decision_pose(
    scripted: tuple[EpisodeResult, Recording, Path],
) -> None:
    result, rec, _ = scripted
    by_step = dict(rec.one("/world/robot", "Transform3D:translation"))
    for d in result.decisions:
        x, y, yaw = d["pose"]
        assert by_step[d["step"]] == pytest.approx([x, y, 0.0], abs=1e-5)
    quats = dict(rec.one("/world/robot", "Transform3D:quaternion"))
    yaw0 = result.decisions[0]["pose"][2]
    assert quats[0] == pytest.approx([0.0, 0.0, math.sin(yaw0 / 2), math.cos(yaw0 / 2)], abs=1e-6)
    assert sorted(by_step) == [0, 1, 2, 3]  # STOP does not move: step 3's pose lasts
    assert by_step[3] == pytest.approx([*result.trajectory[-1], 0.0], abs=1e-5)


def test_sim_time_follows_the_trajectory(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    result, rec, _ = scripted
    samples = rec.one("/world/robot", "Transform3D:translation", timeline="sim_time")
    times = [t for t, _ in samples]
    assert times == sorted(times) and times[0] == 0
    assert len(samples) > 3 * len(result.decisions)  # many samples per move
    # every sampled position lies on the recorded trajectory (within the thinning)
    traj = result.trajectory
    for _, (x, y, _z) in samples:
        assert np.min(np.hypot(traj[:, 0] - x, traj[:, 1] - y)) < 1e-4
    step_times = {t for t, _ in rec.one("/scores/ac", "Scalars:scalars", timeline="sim_time")}
    assert len(step_times) == 4 and max(step_times) == max(times)  # STOP adds no time


def test_text_logs(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    _, rec, _ = scripted
    assert rec.one("/log/instruction", "TextLog:text") == [(0, make_episode().instruction)]
    assert rec.one("/log/keyphrase", "TextLog:text") == [
        (0, "keyphrase 0: the plant"),
        (1, "keyphrase 1: the red sofa"),
    ]
    assert rec.one("/log/backtrack", "TextLog:text") == [(2, "backtrack 1")]
    decisions = rec.one("/log/decision", "TextLog:text")
    assert [t for t, _ in decisions] == [0, 1, 2, 3]
    assert "view=right" in decisions[0][1] and '"the plant"' in decisions[0][1]
    assert rec.one("/log/stop", "TextLog:text") == [
        (3, "STOP: activity_grounded"),
        (4, "scripted: episode ended: activity_grounded"),
    ]


def test_static_scene_map_and_goal(
    scripted: tuple[EpisodeResult, Recording, Path], env: NavEnv
) -> None:
    _, rec, _ = scripted
    assert rec.static("/world/scene/furniture/box", "Boxes3D:labels") == ["sofa"]
    assert rec.static("/world/scene/furniture/cylinder", "Cylinders3D:labels") == ["plant"]
    walls = rec.static("/world/scene/structure/box", "Boxes3D:half_sizes")
    assert len(walls) == 4 and walls[0] == pytest.approx([3.0, 0.05, 1.0])
    assert rec.static("/world/scene/ceiling/box", "Boxes3D:labels") == ["room_1/ceiling"]
    scene_entities = [e for e in rec.entities() if e.startswith("/world/scene/")]
    assert len(scene_entities) == 5  # no robot geom among them
    assert len(rec.static("/world/robot/body/cylinder", "Cylinders3D:radii")) == 2  # base, mast
    png = bytes(rec.static("/map/occupancy", "EncodedImage:blob")[0])
    assert Image.open(io.BytesIO(png)).size == env.navmap.occupancy.shape[::-1]
    [(u, v)] = rec.static("/map/goal", "Points2D:positions")
    res, (x0, y0), rows = env.navmap.resolution, env.navmap.origin, env.navmap.occupancy.shape[0]
    assert (u, v) == pytest.approx(((1.2 - x0) / res, rows - (1.2 - y0) / res), abs=1e-3)
    assert rec.static("/world/goal", "Boxes3D:labels") == ["sofa"]


def test_waypoints_and_blueprint(scripted: tuple[EpisodeResult, Recording, Path]) -> None:
    result, rec, path = scripted
    points = rec.rows("/world/waypoint", "Points3D:positions")
    assert [(t, p[0][:2]) for t, p in points] == [
        (d["step"], pytest.approx(d["waypoint"])) for d in result.decisions if d["waypoint"]
    ]
    assert [t for t, _ in rec.one("/world/waypoint", "Clear:is_recursive")] == [3]  # STOP
    [bp] = rec.reader.blueprints()
    assert bp.application_id == rec.reader.recordings()[0].application_id == "clipnav"
    origins = []
    for chunk in rec.reader.stream(store=bp):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins += [o for o in batch.column("ViewBlueprint:space_origin").to_pylist() if o]
    flat = {o[0] if isinstance(o, list) else o for o in origins}
    assert {f"world/robot/cam_{n}" for n in CAMERA_NAMES} | {
        "world",
        "map",
        "scores",
        "log",
    } <= flat
    assert path.stat().st_size < 1_000_000


# ---- more runs


def test_factory_writes_one_complete_file_per_episode(env: NavEnv, tmp_path: Path) -> None:
    eps = [make_episode("a/1", "first instruction"), make_episode("b 2", "second instruction")]
    make = observer_factory(tmp_path / "rrd", [SceneJob(Path("tiny"), tuple(eps))])
    checker = SuccessChecker(env.scene, env.data)
    for e in eps:
        run_episode(
            env, RandomWalk(RandomWalkConfig(steps=2)), e, checker, seed=3, observer=make(e)
        )
    assert pickle.loads(pickle.dumps(make)) == make  # ships to worker processes
    files = sorted(p.name for p in (tmp_path / "rrd").iterdir())
    assert files == ["tiny__a_1.rrd", "tiny__b_2.rrd"]
    for e in eps:
        rec = Recording(episode_file(tmp_path / "rrd", e))
        assert rec.one("/log/instruction", "TextLog:text") == [(0, e.instruction)]
        assert rec.steps() == {0, 1, 2, 3}  # 2 waypoints, STOP, end
        assert len(rec.reader.recordings()) == 1


def test_raw_images_and_depth(tmp_path: Path) -> None:
    robot = RobotConfig(width=W, height=H, depth=True)
    write_scene_dir(tmp_path / "scene", SCENE_XML, META, robot)
    with NavEnv(load_scene(tmp_path / "scene", robot), EnvConfig(robot=robot)) as env:
        observer = RerunObserver(tmp_path / "d.rrd", jpeg_quality=None, depth=True)
        run_episode(env, RandomWalk(RandomWalkConfig(steps=1)), make_episode(),
                    SuccessChecker(env.scene, env.data), observer=observer)  # fmt: skip
    rec = Recording(tmp_path / "d.rrd")
    for name in CAMERA_NAMES:
        fmt = rec.one(f"/world/robot/cam_{name}/image", "Image:format")
        assert len(fmt) == 2 and fmt[0][1]["width"] == W and fmt[0][1]["height"] == H
        depth = rec.one(f"/world/robot/cam_{name}/depth", "DepthImage:format")
        assert len(depth) == 2 and (depth[0][1]["width"], depth[0][1]["height"]) == (W, H)
        assert rec.one(f"/world/robot/cam_{name}/depth", "DepthImage:meter")[0][1] == 1000.0


def test_abort_finishes_the_file(env: NavEnv, tmp_path: Path) -> None:
    observer = RerunObserver(tmp_path / "failed.rrd")
    obs, _ = env.reset(options={"pose": make_episode().start})
    observer.on_reset(env, make_episode(), obs)
    observer.on_abort(env, RuntimeError("navigator crashed"))
    rec = Recording(tmp_path / "failed.rrd")
    assert rec.one("/log/stop", "TextLog:text") == [
        (0, "episode failed: RuntimeError: navigator crashed")
    ]
    assert rec.one("/log/stop", "TextLog:level") == [(0, "ERROR")]
    assert rec.steps() == {0}


def test_observer_errors(tmp_path: Path) -> None:
    with pytest.raises(
        ConfigError, match=r"jpeg_quality must be an int in \[1, 100\] or None, got 0"
    ):
        RerunObserver(tmp_path / "x.rrd", jpeg_quality=0)
    with pytest.raises(ConfigError, match="is an .rrd file"):
        RerunObserver(tmp_path / "x.txt")
    with pytest.raises(ConfigError, match="on_reset must come before"):
        RerunObserver(tmp_path / "x.rrd").on_decision(None, {"step": 0}, None, {})  # type: ignore[arg-type]
    same = [make_episode("a/1"), make_episode("a_1")]
    with pytest.raises(ConfigError, match="would both write"):
        observer_factory(tmp_path, [SceneJob(Path("tiny"), tuple(same))])


# ---- pure helpers


def test_thin_polyline() -> None:
    pts = np.array([[0, 0], [0.01, 0], [0.06, 0], [0.07, 0], [0.2, 0], [0.21, 0]])
    assert thin_polyline(pts, 0.05).tolist() == [[0, 0], [0.06, 0], [0.2, 0], [0.21, 0]]
    assert thin_polyline(np.zeros((0, 2))).shape == (0, 2)


def test_segment_poses_from_positions() -> None:
    # turn in place (no motion), drive +x, drive +y; the last yaw is the env's
    info = {"trajectory": [[0, 0], [0, 0], [1, 0], [1, 1]]}
    times, poses = segment_poses(info, 2.0, 2.25, 0.1, (0.5, 1.2))
    assert times.tolist() == pytest.approx([2.0, 2.1, 2.2, 2.25])
    assert poses[:, 2].tolist() == pytest.approx([0.5, 0.5, 0.0, 1.2])
    assert poses[:, :2].tolist() == info["trajectory"]
    # samples closer than 1/30 s are thinned, the last is kept
    dense = {"trajectory": np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])}
    times, poses = segment_poses(dense, 0.0, 0.1, 0.01, (0.0, 0.0))
    assert times.tolist() == pytest.approx([0.0, 0.04, 0.08, 0.1])
    given = {
        "trajectory": [[0, 0], [1, 0]],
        "trajectory_time": [3.0, 4.0],
        "trajectory_yaw": [0.1, 0.2],
    }
    times, poses = segment_poses(given, 0.0, 9.0, 0.1, (0.0, 0.0))
    assert times.tolist() == [3.0, 4.0] and poses[:, 2].tolist() == [0.1, 0.2]


def test_describe_decision() -> None:
    d = {"step": 3, "action": "waypoint", "keyphrase": "the sofa", "chosen_view": "left",
         "kgs": [0.1, 0.25, 0.5, 1.0], "ac_score": 0.2, "waypoint": [1.2, -3.456]}  # fmt: skip
    assert describe_decision(d) == (
        'step 3 waypoint "the sofa" view=left kgs=[0.10 0.25 0.50 1.00] ac=0.20 -> (1.20, -3.46)'
    )
    assert (
        describe_decision({"step": 0, "action": "stop", "stop_reason": "budget"})
        == "step 0 stop [budget]"
    )


# ---- replay


def test_replay_file_errors(tmp_path: Path) -> None:
    with pytest.raises(replay_mod.ReplayError, match="not an .rrd file"):
        replay_mod.replay(tmp_path / "x.txt")
    with pytest.raises(replay_mod.ReplayError, match="no recording at"):
        replay_mod.replay(tmp_path / "missing.rrd")
    (tmp_path / "fake.rrd").write_bytes(b"PK\x03\x04 not rerun")
    with pytest.raises(replay_mod.ReplayError, match="not a Rerun recording"):
        replay_mod.replay(tmp_path / "fake.rrd")
    assert issubclass(replay_mod.ReplayError, ClipNavError)


def test_replay_without_display(
    scripted: tuple[EpisodeResult, Recording, Path],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, _, path = scripted
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert replay_mod.replay(path) == 1
    err = capsys.readouterr().err
    viewer = replay_mod.viewer_executable()
    assert os.path.isabs(viewer) and os.access(viewer, os.X_OK)
    assert "no display" in err and f"rerun {path}" in err
    assert f"  viewer here: {viewer}\n" in err
    assert f"here, in a browser:  {viewer} --serve-web --bind 127.0.0.1 {path}" in err
    assert replay_mod.replay(path, spawn=False) == 0
    out = capsys.readouterr().out
    assert f"rerun {path}" in out and f"viewer here: {viewer}" in out


def test_how_to_open_without_a_viewer_says_how_to_install_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def missing() -> str:
        raise replay_mod.ReplayError("not installed")

    monkeypatch.setattr(replay_mod, "viewer_executable", missing)
    text = replay_mod.how_to_open(tmp_path / "a.rrd")
    assert f"  no viewer installed here: {replay_mod.install_hint()}\n" in text
    assert f"here, in a browser:  rerun --serve-web --bind 127.0.0.1 {tmp_path / 'a.rrd'}" in text


@pytest.mark.skipif(sys.platform.startswith("win"), reason="shell script viewer stand-in")
def test_replay_runs_the_viewer_bound_to_localhost(
    scripted: tuple[EpisodeResult, Recording, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, _, path = scripted
    args = tmp_path / "args"
    fake = tmp_path / "rerun"
    script = f'#!/bin/sh\necho "$@" > {args}\n[ -n "$FAIL" ] && echo "boom: no GPU" >&2 && exit 3\n'
    fake.write_text(script + "exit 0\n")
    fake.chmod(0o755)
    monkeypatch.setattr(replay_mod, "viewer_executable", lambda: str(fake))
    monkeypatch.setenv("DISPLAY", ":0")
    assert replay_mod.replay(path) == 0
    assert args.read_text().split() == ["--bind", "127.0.0.1", str(path)]
    assert capsys.readouterr().out == f"clipnav replay: running {fake} --bind 127.0.0.1 {path}\n"
    monkeypatch.setenv("FAIL", "1")
    assert replay_mod.replay(path) == 1
    err = capsys.readouterr().err
    assert "exited with status 3" in err and "boom: no GPU" in err and "--serve-web" in err
    assert os.path.exists(path)
