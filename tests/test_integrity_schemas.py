"""Files read through strict schemas: a benchmark's ``benchmark.json`` (`eval --benchmark`,
`grounding-data --benchmark`) and the public REVERIE, connectivity and R2R-CE files
(`episodes import`); the grounding-data manifest is in test_integrity_manifest.py. Each
bad file is refused with exit 2 and one line naming the file, the item and the field; no
input changes and no output is made."""

from __future__ import annotations

import gzip
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from clipnav.tools.cli.main import main

from tests import scan_fixtures as fx
from tests.integrity import RANDOM, assert_refused, build_house, copy_house, edit_json

Change = Callable[[Any], Any]
"""Changes parsed JSON in place (or returns its replacement)."""


def at(path: str, value: Any) -> Change:
    """Set the value at a dotted path with list indices (``"scenes.0.dir"``)."""

    def change(data: Any) -> None:
        *parents, last = path.split(".")
        target = data
        for k in parents:
            target = target[int(k)] if isinstance(target, list) else target[k]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value

    return change


def delete(path: str) -> Change:
    def change(data: Any) -> None:
        *parents, last = path.split(".")
        target = data
        for k in parents:
            target = target[int(k)] if isinstance(target, list) else target[k]
        del target[int(last) if isinstance(target, list) else last]

    return change


def replace_with(value: Any) -> Change:
    return lambda data: value


# ------------------------------------------------------------------ benchmark.json
@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_schemas"))


def write_benchmark(tmp: Path, house: Path) -> Path:
    """A benchmark of one scene, the house, named by a path relative to the benchmark."""
    d = copy_house(house, tmp / "in")
    bench = tmp / "in" / "bench"
    bench.mkdir()
    entry = {
        "dir": "../house",
        "scene": "house",
        "split": "seen",
        "episodes": "../house/episodes.json",
    }
    manifest = {"format": "clipnav-benchmark", "version": 1, "episodes_per_scene": 2}
    (bench / "benchmark.json").write_text(json.dumps({**manifest, "scenes": [entry]}))
    assert d.is_dir()
    return bench


def twice(data: Any) -> None:
    data["scenes"].append(dict(data["scenes"][0], scene="house_b"))


BENCHMARKS: dict[str, tuple[Change, list[str]]] = {
    "a version from the future": (at("version", 2), ["format version 2 is newer"]),
    "another format": (at("format", "clipnav-episodes"), ["is not a clipnav benchmark"]),
    "a list": (replace_with([{"dir": "x"}]), ["holds a JSON list, not an object"]),
    "scenes an object": (at("scenes", {"dir": "x"}), ["field scenes", "valid list"]),
    "dir a number": (at("scenes.0.dir", 42), ["scene 42 (scenes[0])", "field dir", "got 42"]),
    "dir missing": (delete("scenes.0.dir"), ["scenes[0]", "field dir", "required but missing"]),
    "a typo in a key": (
        at("scenes.0.episode", "x.json"),
        ["scene '../house' (scenes[0])", "field episode", "not a field of this file"],
    ),  # fmt: skip
    "style C": (at("scenes.0.style", "C"), ["field style", "'A' or 'B'", "got 'C'"]),
    "seed negative": (at("scenes.0.seed", -1), ["field seed", "greater than or equal to 0"]),
    "seed a float": (at("scenes.0.seed", 1.0), ["field seed", "valid integer, got 1.0"]),
    "episodes_per_scene true": (
        at("episodes_per_scene", True),
        ["field episodes_per_scene", "got True"],
    ),  # fmt: skip
    "episodes_per_scene 0": (
        at("episodes_per_scene", 0),
        ["field episodes_per_scene", "greater than or equal to 1"],
    ),  # fmt: skip
    "a directory named twice": (
        twice,
        ["scene '../house' (scenes[1])", "field dir", "named twice (scenes[0] too)"],
    ),  # fmt: skip
}


@pytest.mark.parametrize(
    "change, expected", [pytest.param(*v, id=k) for k, v in BENCHMARKS.items()]
)
def test_a_bad_benchmark_json_is_refused_by_eval(
    change: Change,
    expected: list[str],
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bench = write_benchmark(tmp_path, house)
    edit_json(bench / "benchmark.json", change)
    out = tmp_path / "results"
    args = ["eval", "--benchmark", str(bench), "--out", str(out), *RANDOM]
    expected = [f"clipnav eval: error: {bench / 'benchmark.json'}", *expected]
    assert_refused(capsys, args, expected, inputs=[tmp_path / "in"], outputs=[out])


def test_the_benchmark_itself_passes(house: Path, tmp_path: Path) -> None:
    bench = write_benchmark(tmp_path, house)
    out = tmp_path / "results"
    assert main(["eval", "--benchmark", str(bench), "--out", str(out), *RANDOM]) == 0
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2


def test_grounding_data_needs_the_split_of_each_benchmark_scene(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = write_benchmark(tmp_path, house)
    edit_json(bench / "benchmark.json", delete("scenes.0.split"))
    out = tmp_path / "data"
    args = ["grounding-data", "--benchmark", str(bench), "--out", str(out), "--no-progress"]
    expected = [str(bench / "benchmark.json"), "scene '../house' (scenes[0])", "field split"]
    assert_refused(capsys, args, expected, inputs=[tmp_path / "in"], outputs=[out])


# ------------------------------------------------------------------ episodes import
def write_dataset(tmp: Path) -> dict[str, Path]:
    """The scan fixtures' REVERIE, connectivity and R2R-CE files under ``tmp / "in"``."""
    inputs = tmp / "in"
    inputs.mkdir()
    reverie = inputs / "REVERIE_val_seen.json"
    reverie.write_text(json.dumps(fx.reverie_data()))
    r2rce = inputs / "val_unseen.json"
    r2rce.write_text(json.dumps(fx.r2rce_data()))
    return {
        "reverie": reverie,
        "connectivity": fx.write_connectivity(inputs / "connectivity"),
        "r2rce": r2rce,
    }


def import_args(files: dict[str, Path], kind: str, out: Path) -> list[str]:
    args = ["episodes", "import", "--scan", fx.SCAN, "--out", str(out)]
    if kind == "r2rce":
        return [*args, "--r2rce", str(files["r2rce"])]
    connectivity = ["--connectivity", str(files["connectivity"].parent)]
    return [*args, "--reverie", str(files["reverie"]), *connectivity]


def second_path_id(data: Any) -> None:
    data[1]["id"] = data[0]["id"]


def second_viewpoint_id(data: Any) -> None:
    data[1]["image_id"] = data[0]["image_id"]


def second_episode_id(data: Any) -> None:
    data["episodes"][1]["episode_id"] = 1


REVERIE = "reverie"
CONNECTIVITY = "connectivity"
R2RCE = "r2rce"
IMPORTS: dict[str, tuple[str, str, Change, list[str]]] = {
    # REVERIE: (file changed, command kind, change, expected)
    "REVERIE heading a string": (
        REVERIE, REVERIE, at("0.heading", "1.57"),
        ["path '11_1' ([0])", "field heading", "valid number, got '1.57'"],
    ),
    "REVERIE heading true": (
        REVERIE, REVERIE, at("1.heading", True), ["path '12_0' ([1])", "field heading", "got True"]
    ),
    "REVERIE distance NaN": (
        REVERIE, REVERIE, at("0.distance", float("nan")), ["field distance", "finite number"]
    ),
    "REVERIE no instructions": (
        REVERIE, REVERIE, at("0.instructions", []), ["field instructions", "at least 1 item"]
    ),
    "REVERIE an instruction a number": (
        REVERIE, REVERIE, at("0.instructions", [42]), ["field instructions[0]", "valid string"]
    ),
    "REVERIE an empty path": (REVERIE, REVERIE, at("1.path", []), ["([1])", "field path"]),
    "REVERIE objId a string": (
        REVERIE, REVERIE, at("0.objId", "1"), ["field objId", "valid integer, got '1'"]
    ),
    "REVERIE path_id a float": (
        REVERIE, REVERIE, at("0.path_id", 11.5), ["field path_id", "an int >= 0 or a non-empty"]
    ),
    "REVERIE a path id named twice": (
        REVERIE, REVERIE, second_path_id, ["path '11_1' ([1])", "field id", "named twice ([0] too)"]
    ),
    "REVERIE a viewpoint not in the graph": (
        REVERIE, REVERIE, at("0.path.1", "vp_zz"),
        ["path '11_1' ([0])", "field path", "['vp_zz'] are not in the connectivity graph"],
    ),
    "REVERIE an id that cannot name a file": (
        REVERIE, REVERIE, at("0.id", "11,1"), ["path '11,1' ([0])", "must not contain ','"]
    ),
    "REVERIE an object": (
        REVERIE, REVERIE, replace_with({"paths": []}), ["a REVERIE file is a list of paths"]
    ),
    # connectivity
    "connectivity a pose of 15 numbers": (
        CONNECTIVITY, REVERIE, delete("0.pose.15"),
        ["viewpoint 'vp_a' ([0])", "field pose", "at least 16 items"],
    ),
    "connectivity height a string": (
        CONNECTIVITY, REVERIE, at("1.height", "1.5"),
        ["viewpoint 'vp_b' ([1])", "field height", "got '1.5'"],
    ),
    "connectivity a pose with inf": (
        CONNECTIVITY, REVERIE, at("2.pose.3", float("inf")), ["field pose[3]", "finite number"]
    ),
    "connectivity included 'yes'": (
        CONNECTIVITY, REVERIE, at("0.included", "yes"), ["field included", "valid boolean"]
    ),
    "connectivity a viewpoint named twice": (
        CONNECTIVITY, REVERIE, second_viewpoint_id,
        ["viewpoint 'vp_a' ([1])", "field image_id", "named twice ([0] too)"],
    ),
    "connectivity visible of the wrong length": (
        CONNECTIVITY, REVERIE, at("0.visible", [True]),
        ["field visible", "has 1 entries, not one per viewpoint (3)"],
    ),
    # R2R-CE
    "R2R-CE a zero quaternion": (
        R2RCE, R2RCE, at("episodes.0.start_rotation", [0, 0, 0, 0]),
        ["episode 1 (episodes[0])", "field start_rotation", "not a rotation quaternion"],
    ),
    "R2R-CE a start position with NaN": (
        R2RCE, R2RCE, at("episodes.1.start_position.1", float("nan")),
        ["episode 2 (episodes[1])", "field start_position[1]", "finite number"],
    ),
    "R2R-CE no goals": (
        R2RCE, R2RCE, at("episodes.0.goals", []), ["field goals", "at least 1 item"]
    ),
    "R2R-CE a radius of 0": (
        R2RCE, R2RCE, at("episodes.0.goals.0.radius", 0),
        ["field goals[0].radius", "greater than 0"],
    ),
    "R2R-CE an instruction a number": (
        R2RCE, R2RCE, at("episodes.0.instruction.instruction_text", 42),
        ["field instruction.instruction_text", "valid string, got 42"],
    ),
    "R2R-CE an empty reference path": (
        R2RCE, R2RCE, at("episodes.0.reference_path", []), ["field reference_path", "at least 1"]
    ),
    "R2R-CE episode_id a float": (
        R2RCE, R2RCE, at("episodes.0.episode_id", 1.5),
        ["episodes[0]", "field episode_id", "an int >= 0 or a non-empty string"],
    ),
    "R2R-CE an episode id named twice": (
        R2RCE, R2RCE, second_episode_id,
        ["episode 1 (episodes[1])", "field episode_id", "named twice (episodes[0] too)"],
    ),
    "R2R-CE geodesic distance negative": (
        R2RCE, R2RCE, at("episodes.0.info.geodesic_distance", -1.0),
        ["field info.geodesic_distance", "greater than or equal to 0"],
    ),
    "R2R-CE a list": (R2RCE, R2RCE, replace_with([]), ["holds a JSON list, not an object"]),
}  # fmt: skip


@pytest.mark.parametrize(
    "which, kind, change, expected", [pytest.param(*v, id=k) for k, v in IMPORTS.items()]
)
def test_a_bad_dataset_file_is_refused_by_episodes_import(
    which: str,
    kind: str,
    change: Change,
    expected: list[str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    files = write_dataset(tmp_path)
    edit_json(files[which], change)
    out = tmp_path / "out" / "episodes.json"
    expected = [f"clipnav episodes: error: {files[which]}", *expected]
    args = import_args(files, kind, out)
    assert_refused(capsys, args, expected, inputs=[tmp_path / "in"], outputs=[out.parent])


def test_the_dataset_files_themselves_import(tmp_path: Path) -> None:
    files = write_dataset(tmp_path)
    gz = files["r2rce"].with_suffix(".json.gz")
    with gzip.open(gz, "wt") as fh:
        fh.write(files["r2rce"].read_text())
    files["r2rce"] = gz
    for kind in (REVERIE, R2RCE):
        out = tmp_path / kind / "episodes.json"
        assert main(import_args(files, kind, out)) == 0
        assert len(json.loads(out.read_text())["episodes"]) == 2
