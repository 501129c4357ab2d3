"""REVERIE-style episodes for apartments: every reference is true, paths are right."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.geometry import distance_to_box, point_in_polygon, polyline_length, wrap_angle
from clipnav.sim.scene import Room, SceneMeta, load_scene
from clipnav.tools.episodes.apartment import ORDINALS
from clipnav.tools.episodes.benchmark_set import build_scene, make_episodes
from clipnav.tools.episodes.episode import Episode, load_episodes
from clipnav.tools.evaluation.success import SuccessChecker
from matplotlib.path import Path as MplPath

SEED = 7  # a style-A apartment with an en-suite bathroom


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Episode]]:
    d = tmp_path_factory.mktemp("apt") / "apt"
    _, eps = build_scene(SEED, "A", d, episodes=12)
    return d, eps


@pytest.fixture(scope="module")
def env(built: tuple[Path, list[Episode]]) -> Iterator[NavEnv]:
    with NavEnv(load_scene(built[0]), EnvConfig()) as e:
        e.reset(seed=0)
        yield e


def room_at(meta: SceneMeta, xy: np.ndarray) -> Room | None:
    """The innermost room whose polygon contains ``xy`` (en-suites before their parent)."""
    hits = [r for r in meta.rooms if point_in_polygon(xy, r.polygon_array)]
    return min(hits, key=lambda r: r.area) if hits else None


def test_episodes_file_round_trips_and_is_deterministic(
    built: tuple[Path, list[Episode]], tmp_path: Path
) -> None:
    d, eps = built
    assert load_episodes(d / "episodes.json") == eps
    assert len(eps) == 12 and len({e.id for e in eps}) == 12
    again = make_episodes(d, 12, SEED, "seen", force=True)
    assert [e.to_json() for e in again] == [e.to_json() for e in eps]
    other = make_episodes(d, 12, SEED + 1, "seen", force=True)
    assert [e.instruction for e in other] != [e.instruction for e in eps]
    make_episodes(d, 12, SEED, "seen", force=True)  # leave the fixture's file as it was


def test_instruction_names_the_target_and_its_room(
    built: tuple[Path, list[Episode]], env: NavEnv
) -> None:
    meta = env.scene.meta
    for e in built[1]:
        obj = meta.object(e.goal.object_id or "")
        room = meta.room(obj.room_id or "")
        text = e.instruction.lower()
        assert obj.category in text and room.type in text, e.instruction
        extra = dict(e.extra)
        assert extra["object_reference"] in text and extra["room_reference"] in text
        colours = re.findall(rf"the (\w+) {obj.category}", extra["object_reference"])
        for c in colours:  # a colour word in the reference is one of the object's colours
            assert c in obj.colors, (e.instruction, obj.colors)
        start_room = room_at(meta, e.start.xy)
        assert start_room is None or start_room.id != room.id


def test_paths_start_at_start_and_end_at_a_success_point(
    built: tuple[Path, list[Episode]], env: NavEnv
) -> None:
    checker = SuccessChecker(env.scene, env.data)
    lengths = []
    for e in built[1]:
        ref = e.reference_array
        np.testing.assert_allclose(ref[0], e.start.xy, atol=1e-9)
        np.testing.assert_allclose(ref[-1], e.goal.point, atol=1e-9)
        assert e.shortest_path_length == pytest.approx(polyline_length(ref))
        # vertices may sit on obstacle corners; every segment is traversable
        assert all(
            env.navmap.grid_line_of_sight(p, q) for p, q in zip(ref[:-1], ref[1:], strict=True)
        )
        goal = np.asarray(e.goal.point)
        assert (
            distance_to_box(goal, np.asarray(e.goal.position), np.asarray(e.goal.size), e.goal.yaw)
            <= 1.5
        )
        assert checker.at(goal, e.goal)
        lengths.append(e.shortest_path_length)
    assert sum(4.0 <= x <= 12.0 for x in lengths) >= 0.6 * len(lengths)


def _room_distances(env: NavEnv, start: np.ndarray) -> dict[str, float]:
    """Geodesic metres from ``start`` to the nearest navigable point of each room."""
    field = env.navmap.distance_field(start)
    pts = env.navmap.free_points()
    cells = env.navmap.world_to_cell(pts)
    out = {}
    for room in env.scene.meta.rooms:
        inside = MplPath(room.polygon_array).contains_points(pts)
        vals = field[cells[inside, 0], cells[inside, 1]]
        out[room.id] = float(vals.min()) if len(vals) else math.inf
    return out


def test_room_references_are_true(built: tuple[Path, list[Episode]], env: NavEnv) -> None:
    meta = env.scene.meta
    checked = {"ordinal": 0, "side": 0, "inside": 0}
    for e in built[1]:
        room = meta.room(meta.object(e.goal.object_id or "").room_id or "")
        ref = dict(e.extra)["room_reference"]
        if " inside " in ref:
            assert (
                room.parent is not None and meta.room(room.parent).type in ref.split(" inside ")[1]
            )
            checked["inside"] += 1
            room = meta.room(room.parent)
        for i, word in enumerate(ORDINALS):
            if re.search(rf"\b{word} {room.type}\b", ref):
                d = _room_distances(env, e.start.xy)
                peers = sorted(
                    (r for r in meta.rooms if r.type == room.type), key=lambda r: d[r.id]
                )
                assert peers[i].id == room.id, (e.instruction, [(r.id, d[r.id]) for r in peers])
                checked["ordinal"] += 1
        m = re.search(rf"{room.type} on the (left|right)", ref)
        if m:
            vec = room.centroid - e.start.xy
            bearing = wrap_angle(math.atan2(vec[1], vec[0]) - e.start.yaw)
            assert (bearing > 0) == (m.group(1) == "left"), e.instruction
            checked["side"] += 1
    assert checked["ordinal"] + checked["side"] + checked["inside"] >= 2, checked
