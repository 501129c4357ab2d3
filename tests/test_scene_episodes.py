"""Episodes for any scene (tools/episodes/scene): imported MP3D and HM3D scans get true,
reachable, visible goals; the report says why objects were skipped; `episodes make`,
`benchmark-build --scenes` and `eval` with the oracle run end to end on them."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.geometry import distance_to_box, point_in_polygon, polyline_length
from clipnav.sim.importer import ImportConfig, import_scene
from clipnav.sim.scene import Room, SceneMeta, SceneObject, load_scene
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.apartment import ApartmentEpisodeGenerator, EpisodeGenConfig
from clipnav.tools.episodes.benchmark_set import load_benchmark
from clipnav.tools.episodes.episode import Episode, load_episodes
from clipnav.tools.episodes.scene import SKIP_REASONS, EpisodeMakeError, make_episodes, report_of
from clipnav.tools.evaluation.success import SuccessChecker

from tests import hm3d_fixtures as hx
from tests import scan_fixtures as fx


@pytest.fixture(scope="module")
def mp3d(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("mp3d")
    obj = fx.write_room_obj(root / "src")
    house = fx.write_house(root / f"{fx.SCAN}.house")
    import_scene(ImportConfig(mesh=obj, out=root / "scene", house=house), progress=False)
    return root / "scene"


@pytest.fixture(scope="module")
def hm3d(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("hm3d")
    basis = hx.write_hm3d(root / "src")
    import_scene(ImportConfig(mesh=basis, out=root / "scene"), progress=False)
    return root / "scene"


def room_at(meta: SceneMeta, xy: np.ndarray) -> Room | None:
    hits = [r for r in meta.rooms if point_in_polygon(xy, r.polygon_array)]
    return min(hits, key=lambda r: r.area) if hits else None


def _check_true_reachable_visible(scene_dir: Path, episodes: list[Episode]) -> None:
    """As for apartments: the instruction names the target and its room, the start lies
    outside that room, the reference path is traversable from the start to a goal point
    within the success radius from which the object is seen."""
    with NavEnv(load_scene(scene_dir), EnvConfig()) as env:
        env.reset(seed=0)
        meta, checker = env.scene.meta, SuccessChecker(env.scene, env.data)
        for e in episodes:
            obj = meta.object(e.goal.object_id or "")
            room = meta.room(obj.room_id or "")
            text = e.instruction.lower()
            assert obj.category in text and room.type in text, e.instruction
            start_room = room_at(meta, e.start.xy)
            assert start_room is None or start_room.id != room.id
            ref = e.reference_array
            np.testing.assert_allclose(ref[0], e.start.xy, atol=1e-9)
            np.testing.assert_allclose(ref[-1], e.goal.point, atol=1e-9)
            assert e.shortest_path_length == pytest.approx(polyline_length(ref))
            assert all(
                env.navmap.grid_line_of_sight(p, q) for p, q in zip(ref[:-1], ref[1:], strict=True)
            )
            goal = np.asarray(e.goal.point)
            box = (np.asarray(obj.position), np.asarray(obj.size), obj.yaw)
            assert distance_to_box(goal, *box) <= e.goal.radius
            assert checker.at(goal, e.goal)  # within the radius and the object in sight


def test_episodes_make_on_an_imported_mp3d_scan(
    mp3d: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eps.json"
    args = ["episodes", "make", "--scene", str(mp3d), "--count", "4", "--seed", "3"]
    assert main([*args, "--split", "val_seen", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    episodes = load_episodes(out)
    assert len(episodes) == 4 and {e.split for e in episodes} == {"val_seen"}
    assert f"wrote {out}: 4 episodes" in text
    assert "2 of 2 objects qualified as targets" in text
    assert {e.goal.object_id for e in episodes} == {"obj_0", "obj_1"}  # couch, dining table
    _check_true_reachable_visible(mp3d, episodes)
    config = EpisodeGenConfig(count=4, seed=3, split="val_seen")
    again, _ = make_episodes(mp3d, config, out, force=True)
    assert [e.to_json() for e in again] == [e.to_json() for e in episodes]


def test_hm3d_scan_gets_episodes_and_runs_eval_with_the_oracle(
    hm3d: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["episodes", "make", "--scene", str(hm3d), "--count", "3"]) == 0
    episodes = load_episodes(hm3d / "episodes.json")
    assert len(episodes) == 3
    _check_true_reachable_visible(hm3d, episodes)
    results = tmp_path / "results"
    [hint] = [s for s in capsys.readouterr().out.splitlines() if s.startswith("run them with")]
    command = hint.removeprefix("run them with: clipnav ").split(" (")[0]
    assert command == f"eval --scene {hm3d} --scorer semantic --out RESULTS"  # names a scorer
    args = command.replace("RESULTS", str(results)).split()
    assert main([*args, "--no-progress"]) == 0  # the hint runs as printed
    lines = (results / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 3
    summary = json.loads((results / "summary.json").read_text())
    assert summary["overall"]["count"] == 3 and summary["overall"]["errors"] == 0


def test_the_report_says_why_objects_were_skipped(hm3d: Path) -> None:
    with NavEnv(load_scene(hm3d), EnvConfig()) as env:
        meta = env.scene.meta
        extra = (
            SceneObject("obj_90", "vase", "room_0", (1.0, 1.0, 0.2), (0.3, 0.3, 0.4)),
            SceneObject("obj_91", "lamp", None, (1.0, 1.0, 0.2), (0.3, 0.3, 0.4)),
            SceneObject("obj_92", "lamp", "room_1", (9.0, 9.0, 0.2), (0.3, 0.3, 0.4)),
        )
        meta = dataclasses.replace(meta, objects=meta.objects + extra)
        seen = {"obj_5", "obj_6"}  # no geometry for the added ones: never seen

        def visible(obj: SceneObject, xy: np.ndarray) -> bool:
            return obj.id in seen

        for generic, vase in ((False, "no_activity"), (True, "not_visible")):
            cfg = EpisodeGenConfig(count=4, seed=0, generic_activities=generic)
            gen = ApartmentEpisodeGenerator(meta, env.navmap, visible, cfg)
            report = report_of(meta, gen, gen.generate())
            assert report.qualified == ("obj_5", "obj_6")
            assert dict(report.skipped) == {
                "obj_90": vase, "obj_91": "no_room", "obj_92": "not_visible"
            }  # fmt: skip
            assert "2 of 5 objects qualified as targets" in report.text()
            assert f"skipped    1: {SKIP_REASONS['no_room']}" in report.text()


def test_a_geometry_only_scene_is_refused(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src")
    import_scene(ImportConfig(mesh=obj, out=tmp_path / "geo"), progress=False)
    with pytest.raises(EpisodeMakeError, match=r"has 0 rooms and 0 objects: episodes need both"):
        make_episodes(tmp_path / "geo", EpisodeGenConfig(count=2))


def test_benchmark_build_from_scenes(
    mp3d: Path, hm3d: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench"
    args = ["benchmark-build", "--scenes", str(mp3d), str(hm3d), "--out", str(out)]
    assert main([*args, "--episodes", "2", "--split", "val_unseen", "--no-progress"]) == 0
    assert [p.resolve() for p in load_benchmark(out)] == [mp3d.resolve(), hm3d.resolve()]
    manifest = json.loads((out / "benchmark.json").read_text())
    assert {e["split"] for e in manifest["scenes"]} == {"val_unseen"}


def test_benchmark_build_options_for_scenes_need_scenes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["benchmark-build", "--out", str(tmp_path / "b"), "--split", "val"]) == 2
    assert "--split, --seed and --generic-activities apply to --scenes" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_benchmark_build_of_a_development_set_starts_at_the_seeds_given(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "dev"
    args = ["benchmark-build", "--out", str(out), "--seen", "1", "--unseen", "0"]
    assert main([*args, "--seen-from", "2000", "--episodes", "1", "--no-progress"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        f"wrote {out / 'benchmark.json'}: 1 seen (style A, seed 2000) + 0 unseen (style B) "
        "scenes, 1 episodes each"
    )
    manifest = json.loads((out / "benchmark.json").read_text())
    assert [(e["dir"], e["seed"], e["split"]) for e in manifest["scenes"]] == [
        ("apartment_A_2000", 2000, "seen")
    ]
    assert main([*args, "--unseen-from", "-1"]) == 2
    assert "--seen-from and --unseen-from must be >= 0, got 0, -1" in capsys.readouterr().err
