"""Rendering grounding data: labels from the segmentation, deterministic, resumable."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.sim.errors import ConfigError
from clipnav.tools.episodes.benchmark_set import BenchmarkConfig
from clipnav.tools.grounding.data import (
    BENCHMARK_SEEDS,
    DataConfig,
    apartment_sources,
    build_data,
    parse_apartments,
    scene_sources,
)
from clipnav.tools.grounding.labels import SURFACES, surface_of
from clipnav.tools.grounding.shards import DataError, load_data, read_manifest

from tests.scenes import write_house

CONFIG = DataConfig(views_per_scene=8, size=32, render_size=64, val_scenes=0)


@pytest.fixture(scope="module")
def house(tmp_path_factory):
    return write_house(tmp_path_factory.mktemp("house") / "house")


def test_views_carry_true_labels_and_rebuild_identically(house, tmp_path):
    build_data(scene_sources([house], CONFIG), tmp_path / "a", CONFIG, progress=False)
    build_data(scene_sources([house], CONFIG), tmp_path / "b", CONFIG, progress=False)
    a, b = load_data(tmp_path / "a"), load_data(tmp_path / "b")
    assert a.images.shape == (8, 32, 32, 3)
    np.testing.assert_array_equal(a.images, b.images)
    assert a.records == b.records
    assert [r.camera for r in a.records[:4]] == ["front", "left", "back", "right"]
    for r in a.records:  # the camera stands in the room its x says (kitchen x < 4 < bedroom)
        assert r.camera_room == ("room_1" if r.pose[0] < 4.0 else "room_2")
        assert set(r.shares) <= {"room_1", "room_2", "obj_1", "obj_2", "obj_3"}
    assert any(r.shares for r in a.records)
    assert read_manifest(tmp_path / "a")["views"] == 8
    assert a.surfaces is not None and a.surfaces.shape == (8, 32, 32)
    np.testing.assert_array_equal(a.surfaces, b.surfaces)
    assert set(np.unique(a.surfaces)) == {0, 1, 2}  # objects, walls, floors (no ceiling)


def test_worker_processes_render_the_same_data(house, tmp_path):
    from dataclasses import replace

    from clipnav.sim.scene import write_scene_dir

    from tests.scenes import house_meta, house_xml

    second = tmp_path / "house_2"
    write_scene_dir(second, house_xml(), replace(house_meta(), name="house_2"))
    sources = scene_sources([house, second], CONFIG)
    build_data(sources, tmp_path / "one", CONFIG, progress=False, workers=1)
    build_data(sources, tmp_path / "two", CONFIG, progress=False, workers=2)
    a, b = load_data(tmp_path / "one"), load_data(tmp_path / "two")
    np.testing.assert_array_equal(a.images, b.images)
    assert a.records == b.records and read_manifest(tmp_path / "one") == read_manifest(
        tmp_path / "two"
    )
    assert [r.scene for r in a.records] == ["house"] * 8 + ["house_2"] * 8


def test_surface_ids_by_geom_name():
    names = {
        "wall_3/s0": "wall",
        "wall_0/a": "wall",
        "wall_5/front_frame_2": "trim",
        "wall_5/front_door": "trim",
        "wall_5/front_handle": "other",
        "room_1/floor": "floor",
        "room_1/floor_1": "floor",  # an L-shaped room's second rectangle
        "room_1/ceiling": "ceiling",
        "room_1/ceiling_1": "ceiling",
        "room_1/ceiling_lamp": "other",
        "room_1/decor_0": "other",
        "door_0/jamb_1": "trim",
        "door_0/leaf": "trim",
        "window_2/stile_0": "trim",
        "window_2/pane_0": "other",
        "door_0/handle_0": "other",
        "obj_4/body": "other",
        "robot/base": "other",
        "": "other",
    }
    assert {n: SURFACES[surface_of(n)] for n in names} == names


def test_a_finished_scene_is_not_rendered_again(house, tmp_path):
    build_data(scene_sources([house], CONFIG), tmp_path, CONFIG, progress=False)
    shard = tmp_path / "shards" / "house.npz"
    before = shard.stat().st_mtime_ns
    build_data(scene_sources([house], CONFIG), tmp_path, CONFIG, progress=False)
    assert shard.stat().st_mtime_ns == before
    other = DataConfig(views_per_scene=12, size=32, render_size=64, val_scenes=0)
    with pytest.raises(DataError, match="holds data made with"):
        build_data(scene_sources([house], other), tmp_path, other, progress=False)


def test_training_apartments_exclude_style_b_and_benchmark_seeds():
    bench = BenchmarkConfig()
    assert {"A": set(bench.seen_seeds), "B": set(bench.unseen_seeds)} == BENCHMARK_SEEDS
    assert parse_apartments("A:1000-1002") == [("A", 1000), ("A", 1001), ("A", 1002)]
    with pytest.raises(ConfigError, match="style B is the unseen style and is never trained on"):
        parse_apartments("B:1000-1001")
    with pytest.raises(ConfigError, match=r"seeds \[8, 9\] are the benchmark's style-A seeds"):
        parse_apartments("A:8-12")
    with pytest.raises(ConfigError, match="must look like 'A:1000-1023'"):
        parse_apartments("1000")


@pytest.mark.parametrize(
    ("appearance", "variants", "expected"),
    [
        ("mixed", False, ["style", "random", "style", "random"]),
        ("mixed", True, ["style", "varied", "style", "varied"]),
        ("random", False, ["random"] * 4),
        ("style", True, ["style"] * 4),
    ],
)
def test_mixed_appearance_alternates_own_and_random_colours(
    tmp_path, appearance, variants, expected
):
    config = DataConfig(appearance=appearance, variants=variants, val_scenes=1)
    sources = apartment_sources("A:1000-1003", tmp_path, config)
    assert [s.appearance for s in sources] == expected
    suffix = {"style": "", "random": "_rand", "varied": "_var"}
    assert [s.directory.name for s in sources] == [
        f"apartment_A_{seed}{suffix[a]}"
        for seed, a in zip(range(1000, 1004), expected, strict=True)
    ]
    assert [s.split for s in sources] == ["train", "train", "train", "val"]


def test_an_imported_scan_with_house_semantics_gives_labelled_views(tmp_path):
    from clipnav.sim.importer import ImportConfig, import_scene
    from clipnav.tools.grounding.captions import content_of

    from tests import scan_fixtures as fx

    obj = fx.write_room_obj(tmp_path / "src")
    house = fx.write_house(tmp_path / f"{fx.SCAN}.house")
    import_scene(ImportConfig(mesh=obj, out=tmp_path / "scan", house=house), progress=False)
    build_data(scene_sources([tmp_path / "scan"], CONFIG), tmp_path / "d", CONFIG, progress=False)
    data = load_data(tmp_path / "d")
    kinds = {data.things(i)[t].kind for i, r in enumerate(data.records) for t in r.shares}
    assert kinds == {"room", "object"}  # .house regions and objects reached the labels
    assert any(content_of(r, data.things(i)).objects for i, r in enumerate(data.records))


def test_a_worker_that_dies_loses_no_scene(tmp_path, capsys):
    from clipnav.tools.grounding.data import _rendered_by_pool

    from tests.pool_helpers import die_once

    jobs = [(str(tmp_path), k, 2) for k in range(6)]
    assert list(_rendered_by_pool(jobs, 2, die_once)) == [0, 10, 20, 30, 40, 50]
    assert (tmp_path / "died_2").exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grounding data: a render worker process died")


def test_workers_that_keep_dying_stop_with_one_line(tmp_path):
    from clipnav.tools.grounding.data import MAX_WORKER_DEATHS, _rendered_by_pool

    from tests.pool_helpers import always_die

    deaths = MAX_WORKER_DEATHS + 1
    with pytest.raises(DataError, match=f"died {deaths} times.*run the command again"):
        list(_rendered_by_pool([(str(tmp_path), 0, 0)], 1, always_die))


def test_a_benchmark_of_existing_scenes_gives_its_own_episodes_to_the_poses(tmp_path):
    import json
    from dataclasses import replace

    from clipnav.sim.geometry import Pose2D
    from clipnav.tools.episodes.episode import load_episodes, save_episodes
    from clipnav.tools.grounding.data import benchmark_sources
    from clipnav.tools.grounding.poses import episode_points

    from tests.integrity import build_house

    house = build_house(tmp_path)
    moved = [
        replace(e, start=Pose2D(6.5, 3.0, 0.0)) for e in load_episodes(house / "episodes.json")
    ]
    bench = tmp_path / "bench"
    (bench / "episodes").mkdir(parents=True)
    save_episodes(bench / "episodes" / "house.json", "house", moved)
    entry = {
        "dir": "../house",
        "scene": "house",
        "split": "seen",
        "episodes": "episodes/house.json",
    }
    (bench / "benchmark.json").write_text(
        json.dumps({"format": "clipnav-benchmark", "version": 1, "scenes": [entry]})
    )
    (source,) = benchmark_sources(bench)
    assert source.episodes == bench / "episodes" / "house.json"
    starts = episode_points(source.directory, source.episodes)[::2]  # start, goal per episode
    assert starts.tolist() == [[6.5, 3.0], [6.5, 3.0]]  # the benchmark's, not the scene's 1.5, 1.0
    assert episode_points(source.directory)[::2].tolist() == [[1.5, 1.0], [1.5, 1.0]]
