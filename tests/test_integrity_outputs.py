"""Inputs are read-only and outputs are replaced whole (group 2): no command writes into a
directory it was given as input; `episodes make`, `apartment` and `import` refuse to
replace an existing output unless --force, and then replace it whole; everything is
checked before the first byte is written."""

from __future__ import annotations

import errno
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.benchmark_set import benchmark_scenes
from clipnav.tools.episodes.episode import load_episodes

from tests import scan_fixtures as fx
from tests.integrity import RANDOM, assert_refused, build_house, checksums, copy_house, edit_json
from tests.scan_fixtures import write_room_obj

Case = Callable[[Path, Path], tuple[list[str], list[str]]]
"""(house copy, tmp dir) -> (command line, expected fragments); every file under the tmp
dir must stay as it was."""


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_outputs"))


def renamed_copy(d: Path, name: str) -> Path:
    """A copy of scene ``d`` named ``name`` in its scene.json (its episodes are d's)."""
    other = d.parent / name
    shutil.copytree(d, other)
    edit_json(other / "scene.json", lambda data: data.update(name=name))
    return other


def broken_third_scene(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    second = renamed_copy(d, "house_b")
    third = renamed_copy(d, "house_c")
    (third / "scene.xml").unlink()
    args = ["benchmark-build", "--scenes", str(d), str(second), str(third)]
    return [*args, "--out", str(tmp / "bench"), "--episodes", "1", "--no-progress"], [
        f"{third} has scene.json but no scene.xml"
    ]


def existing_episodes(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    args = ["episodes", "make", "--scene", str(d), "--count", "1", "--seed", "5"]
    return args, [f"--out {d / 'episodes.json'} exists (a file); pass --force"]


def existing_apartment(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    return ["apartment", "--seed", "1", "--out", str(d)], [f"--out {d} exists (a directory)"]


def existing_import(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    obj = write_room_obj(tmp / "scan")
    return ["import", str(obj), "--out", str(d), "--no-progress"], [f"{d} already exists"]


def import_over_its_input(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    obj = write_room_obj(tmp / "scan")
    args = ["import", str(obj), "--out", str(tmp / "scan"), "--force", "--no-progress"]
    return args, [f"--out {tmp / 'scan'} holds the input {obj}"]


def benchmark_inside_a_scene(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    args = ["benchmark-build", "--scenes", str(d), "--out", str(d / "bench"), "--no-progress"]
    return args, [f"--out {d / 'bench'} is inside the scene {d}"]


def dataset_import(tmp: Path, out: Path, *extra: str) -> list[str]:
    """`episodes import` of the scan fixtures' R2R-CE file into ``out``."""
    r2rce = tmp / "val_seen.json"
    r2rce.write_text(json.dumps(fx.r2rce_data()))
    return [
        "episodes",
        "import",
        "--scan",
        fx.SCAN,
        "--r2rce",
        str(r2rce),
        "--out",
        str(out),
        *extra,
    ]


def import_over_episodes(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    out = d / "episodes.json"
    return dataset_import(tmp, out), [f"--out {out} exists (a file); pass --force"]


def import_over_a_directory(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    return dataset_import(tmp, d, "--force"), [f"--out {d} is a directory; give the episodes file"]


def import_over_its_dataset(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    args = dataset_import(tmp, tmp / "val_seen.json", "--force")
    return args, [f"--out {tmp / 'val_seen.json'} is the input {tmp / 'val_seen.json'}"]


REFUSED: dict[str, Case] = {
    "episodes import --force over its dataset file": import_over_its_dataset,
    "episodes import over an episodes file": import_over_episodes,
    "episodes import --force over a directory": import_over_a_directory,
    "benchmark-build with a broken third scene": broken_third_scene,
    "benchmark-build into a scene": benchmark_inside_a_scene,
    "episodes make over an episodes file": existing_episodes,
    "apartment over a scene": existing_apartment,
    "import over a scene": existing_import,
    "import --force over its own input": import_over_its_input,
}


@pytest.mark.parametrize("case", [pytest.param(c, id=n) for n, c in REFUSED.items()])
def test_an_output_over_an_input_is_refused_and_nothing_changes(
    case: Case, house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path / "in")
    args, expected = case(d, tmp_path)
    assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[tmp_path / "bench"])


def test_benchmark_build_writes_episodes_into_the_benchmark_only(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path / "in")
    other = renamed_copy(d, "house_b")
    scenes = checksums(tmp_path / "in")
    bench = tmp_path / "bench"
    args = ["benchmark-build", "--scenes", str(d), str(other), "--out", str(bench)]
    assert main([*args, "--episodes", "2", "--no-progress"]) == 0
    assert checksums(tmp_path / "in") == scenes  # the scenes' episodes.json as they were
    entries = benchmark_scenes(bench)
    assert [e.episodes for e in entries] == [
        bench / "episodes" / "house.json",
        bench / "episodes" / "house_b.json",
    ]
    assert [len(load_episodes(e.episodes)) for e in entries] == [2, 2]
    out = tmp_path / "results"
    assert main(["eval", "--benchmark", str(bench), "--out", str(out), *RANDOM]) == 0
    records = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(r["scene"] for r in records) == ["house", "house", "house_b", "house_b"]


def test_episodes_make_with_force_replaces_the_file(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path)
    old = (d / "episodes.json").read_text()
    args = ["episodes", "make", "--scene", str(d), "--count", "1", "--seed", "5", "--force"]
    assert main(args) == 0
    new = load_episodes(d / "episodes.json")
    assert len(new) == 1 and (d / "episodes.json").read_text() != old
    assert sorted(p.name for p in d.iterdir() if p.name.startswith(".")) == []  # no temp


def test_apartment_with_force_replaces_the_directory_whole(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "apt"
    assert main(["apartment", "--seed", "3", "--out", str(d), "--episodes", "1"]) == 0
    (d / "notes.txt").write_text("the old scene's file")
    assert main(["apartment", "--seed", "4", "--out", str(d), "--force"]) == 0
    names = {p.name for p in d.iterdir()}
    assert "episodes.json" not in names and "notes.txt" not in names  # nothing of the old
    assert json.loads((d / "scene.json").read_text())["seed"] == 4
    assert [p.name for p in tmp_path.iterdir()] == ["apt"]  # no building / old directory


def test_import_with_force_replaces_the_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    obj = write_room_obj(tmp_path / "scan")
    out = tmp_path / "scene"
    out.mkdir()
    (out / "old.txt").write_text("old")
    assert main(["import", str(obj), "--out", str(out), "--force", "--no-progress"]) == 0
    assert not (out / "old.txt").exists() and (out / "scene.json").is_file()


def test_episodes_import_with_force_replaces_the_file_whole(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path / "in")
    out = d / "episodes.json"
    old = {e.id for e in load_episodes(out)}
    assert main(dataset_import(tmp_path, out, "--force")) == 0
    new = load_episodes(out)
    assert [e.id for e in new] == ["1", "2"] and not old & {e.id for e in new}
    assert {e.scene for e in new} == {fx.SCAN}
    assert sorted(p.name for p in d.iterdir() if p.name.startswith(".")) == []  # no temp


def test_episodes_import_makes_no_folder_when_it_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def full(self: Path, *args: object, **kwargs: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    out = tmp_path / "new" / "deeper" / "episodes.json"
    args = dataset_import(tmp_path, out)
    monkeypatch.setattr(Path, "write_text", full)  # the dataset is written: now the disk is full
    line = assert_refused(capsys, args, [f"cannot write {out}: No space left"], [tmp_path])
    assert line.startswith("clipnav episodes: error: ")
    assert not (tmp_path / "new").exists()
