"""Shards round-trip; empty and corrupt data give clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.tools.grounding.shards import (
    DataError,
    load_data,
    read_manifest,
    read_shard,
    write_shard,
)

from tests.grounding_fixtures import write_tiny_data


def test_shard_round_trip(tmp_path):
    write_tiny_data(tmp_path)
    data = load_data(tmp_path)
    shard = read_shard(tmp_path / "shards/t.npz")
    assert data.images.shape == (24, 32, 32, 3) and data.size == 32
    np.testing.assert_array_equal(data.images[:16], shard.images)
    assert data.records[:16] == shard.records
    assert data.surfaces is not None and data.surfaces.shape == (24, 32, 32)
    np.testing.assert_array_equal(data.surfaces[:16], shard.surfaces)
    np.testing.assert_array_equal(data.surfaces[0, :, 0], [3] * 8 + [1] * 16 + [2] * 8)
    assert data.records[5].shares == {"obj_5": 0.2} and data.records[5].camera == "left"
    assert list(data.split_indices("val")) == list(range(16, 24))
    manifest = read_manifest(tmp_path)
    assert manifest["views"] == 24
    assert manifest["counts"]["object:sofa"] == 3  # views 0, 8, 16


def test_empty_directory_names_the_command(tmp_path):
    with pytest.raises(DataError, match=r"holds no grounding data \(no manifest.json\); make it"):
        load_data(tmp_path)


def test_corrupt_shard_is_named(tmp_path):
    write_tiny_data(tmp_path)
    shard = tmp_path / "shards/t.npz"
    shard.write_bytes(shard.read_bytes()[:200])
    with pytest.raises(DataError, match=r"shard .*t.npz is corrupt .*delete it and rerun"):
        load_data(tmp_path)


def test_mismatched_records_are_refused(tmp_path):
    with pytest.raises(DataError, match="3 images but 0 records"):
        write_shard(tmp_path / "x.npz", np.zeros((3, 8, 8, 3), np.uint8), [])
    write_tiny_data(tmp_path)
    with pytest.raises(
        DataError, match=r"no scenes of splits \('seen',\); it has \['train', 'val'\]"
    ):
        load_data(tmp_path, splits=("seen",))


def test_data_made_before_surfaces_loads_without_them(tmp_path):
    write_tiny_data(tmp_path, surfaces=False)
    data = load_data(tmp_path)
    assert data.surfaces is None and len(data.records) == 24


def test_surfaces_of_another_shape_are_refused(tmp_path):
    from tests.grounding_fixtures import tiny_views

    images, records = tiny_views("t", 4, 0)
    with pytest.raises(DataError, match=r"surfaces must be \(4, 32, 32\) uint8, got \(4, 32, 9\)"):
        write_shard(tmp_path / "x.npz", images, records, np.zeros((4, 32, 9), np.uint8))


def test_an_object_s_room_survives_the_manifest_and_old_entries_have_none():
    from clipnav.tools.grounding.labels import Thing
    from clipnav.tools.grounding.shards import SceneEntry

    things = {
        "room_k": Thing("room_k", "room", "kitchen"),
        "obj_c": Thing("obj_c", "object", "counter", ("white",), "room_k"),
    }
    entry = SceneEntry("s", "train", "shards/s.npz", 4, "A", things)
    as_json = entry.to_json()
    assert as_json["things"]["obj_c"]["room"] == "room_k"
    assert "room" not in as_json["things"]["room_k"]
    assert SceneEntry.from_json(as_json) == entry
    del as_json["things"]["obj_c"]["room"]  # data made before objects kept their room
    assert SceneEntry.from_json(as_json).things["obj_c"].room is None
