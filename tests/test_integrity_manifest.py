"""The grounding-data ``manifest.json`` read through its strict schema (`grounding-train`,
`grounding-data` resuming): each bad manifest is refused with exit 2 and one line naming
the file, the scene and the field; no input changes and no output is made. (Apart from
the tests that render: importing open_clip's stack after a renderer was made can crash.)"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from clipnav.tools.grounding.shards import load_data

from tests.grounding_fixtures import write_tiny_data
from tests.integrity import assert_refused, edit_json
from tests.test_integrity_schemas import at, delete, replace_with

Change = Callable[[Any], Any]


def two_scenes_named_alike(data: Any) -> None:
    data["scenes"][1]["name"] = data["scenes"][0]["name"]


MANIFESTS: dict[str, tuple[Change, list[str]]] = {
    "a version from the future": (at("version", 9), ["format version 9 is newer"]),
    "a list": (replace_with([]), ["holds a JSON list, not an object"]),
    "size a string": (at("size", "32"), ["field size", "valid integer, got '32'"]),
    "views that do not add up": (at("views", 20), ["field views: is 20, but its scenes hold 24"]),
    "scene views a float": (
        at("scenes.0.views", 16.0),
        ["scene 't' (scenes[0])", "field views", "got 16.0"],
    ),  # fmt: skip
    "a shard outside the directory": (
        at("scenes.1.shard", "../../elsewhere.npz"),
        ["scene 'v' (scenes[1])", "field shard", "inside the data directory"],
    ),  # fmt: skip
    "a thing of an unknown kind": (
        at("scenes.0.things.obj_0.kind", "furniture"),
        ["scene 't' (scenes[0])", "field things.obj_0.kind", "got 'furniture'"],
    ),  # fmt: skip
    "an object in no room": (
        at("scenes.0.things.obj_0.room", "room_9"),
        ["scene 't' (scenes[0])", "field things.obj_0.room", "names no room", "'room_9'"],
    ),  # fmt: skip
    "two scenes named alike": (
        two_scenes_named_alike,
        ["scene 't' (scenes[1])", "field name", "named twice"],
    ),  # fmt: skip
    "a negative count": (
        lambda data: data["counts"].update({"room:bedroom": -1}),
        ["field counts.room:bedroom", "greater than or equal to 0"],
    ),  # fmt: skip
    "a share out of range in its config": (
        lambda data: data["config"].update(episode_share=1.5),
        ["field config.episode_share", "less than or equal to 1"],
    ),  # fmt: skip
    "split missing": (
        delete("scenes.0.split"),
        ["scene 't' (scenes[0])", "field split", "required"],
    ),  # fmt: skip
}


@pytest.mark.parametrize("change, expected", [pytest.param(*v, id=k) for k, v in MANIFESTS.items()])
def test_a_bad_manifest_is_refused_by_grounding_train(
    change: Change,
    expected: list[str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = write_tiny_data(tmp_path / "data")
    edit_json(data / "manifest.json", change)
    out = tmp_path / "run"
    args = ["grounding-train", "--data", str(data), "--out", str(out), "--steps", "1"]
    expected = [f"clipnav grounding-train: error: {data / 'manifest.json'}", *expected]
    assert_refused(capsys, [*args, "--no-progress"], expected, inputs=[data], outputs=[out])


def test_the_tiny_data_itself_loads(tmp_path: Path) -> None:
    data = load_data(write_tiny_data(tmp_path / "data"))
    assert len(data.records) == 24 and sorted(data.scenes) == ["t", "v"]


def test_grounding_data_refuses_to_resume_over_a_bad_manifest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "scene"  # never opened: the manifest is read first
    d.mkdir()
    data = write_tiny_data(tmp_path / "data")
    edit_json(data / "manifest.json", at("scenes.0.views", "16"))
    args = ["grounding-data", "--scene", str(d), "--out", str(data), "--no-progress"]
    expected = [str(data / "manifest.json"), "scene 't' (scenes[0])", "field views"]
    assert_refused(capsys, args, expected, inputs=[tmp_path])
