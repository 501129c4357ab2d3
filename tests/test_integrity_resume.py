"""Resume by content (group 3): a recorded episode is skipped only when its episode and
its scene are the ones recorded; otherwise the run is refused, naming the episodes,
unless --rerun-changed, which runs them again."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from clipnav.sim.scene import scene_fingerprint
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.episode import load_episodes
from clipnav.tools.results.records import NEW_KEYS

from tests.integrity import RANDOM, assert_refused, build_house, checksums, copy_house, edit_json

Change = Callable[[Path, Path], list[str]]
"""(house copy, results dir) -> expected fragments, after changing something."""


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_resume"))


@pytest.fixture(scope="module")
def recorded(house: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run of the house's two episodes."""
    out = tmp_path_factory.mktemp("recorded") / "results"
    assert main(["eval", "--scene", str(house), "--out", str(out), *RANDOM]) == 0
    return out


def lines(out: Path) -> list[dict[str, Any]]:
    return [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]


def instruction_changed(d: Path, out: Path) -> list[str]:
    edit_json(d / "episodes.json", lambda data: data["episodes"][1].update(instruction="Go."))
    return ["1 episode(s) that are not the episodes to run now", "house/house_001 (its episode"]


def goal_moved(d: Path, out: Path) -> list[str]:
    def move(data: Any) -> None:
        for e in data["episodes"]:
            e["goal"]["radius"] = 1.0

    edit_json(d / "episodes.json", move)
    return ["2 episode(s)", "house/house_000 (its episode changed)", "house/house_001"]


def scene_changed(d: Path, out: Path) -> list[str]:
    edit_json(d / "scene.json", lambda data: data["objects"][0].update(colors=["red"]))
    return ["house/house_000 (its scene's files changed)", "house/house_001 (its scene's"]


def records_without_fingerprints(d: Path, out: Path) -> list[str]:
    old = [{k: v for k, v in r.items() if k not in NEW_KEYS} for r in lines(out)]
    (out / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in old))
    return ["house/house_000 (recorded without fingerprints by an older clipnav)"]


CHANGES: dict[str, Change] = {
    "an instruction changed under its id": instruction_changed,
    "every goal changed": goal_moved,
    "the scene changed": scene_changed,
    "records of an older clipnav": records_without_fingerprints,
}


@pytest.mark.parametrize("change", [pytest.param(c, id=n) for n, c in CHANGES.items()])
def test_a_changed_episode_is_refused_then_rerun_with_rerun_changed(
    change: Change,
    house: Path,
    recorded: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    d = copy_house(house, tmp_path / "in")
    out = tmp_path / "results"
    (tmp_path / "results").mkdir()
    for f in recorded.iterdir():
        if f.is_file():
            (out / f.name).write_bytes(f.read_bytes())
    # the copy is the recorded scene under another path: a path is not content
    expected = change(d, out)
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM]
    line = assert_refused(capsys, args, [str(out), *expected], inputs=[tmp_path])
    assert "--rerun-changed" in line
    before = lines(out)
    assert main([*args, "--rerun-changed"]) == 0
    err = capsys.readouterr().err
    assert "changed run again" in err
    after = lines(out)
    assert after[: len(before)] == before  # appended, never rewritten
    latest = {r["episode_id"]: r for r in after}
    assert all(r["version"] == 2 and len(r["episode_fingerprint"]) == 64 for r in latest.values())
    assert main(args) == 0  # and now it resumes: nothing changed since
    assert "nothing to run" in capsys.readouterr().err


def test_an_unchanged_resume_with_everything_done_says_so_and_exits_0(
    house: Path, recorded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = checksums(recorded / "episodes.jsonl", house)
    capsys.readouterr()
    assert main(["eval", "--scene", str(house), "--out", str(recorded), *RANDOM]) == 0
    err = capsys.readouterr().err
    assert f"resuming {recorded}: 2 of 2 episodes already recorded" in err
    assert f"every episode of this run is recorded in {recorded}: nothing to run" in err
    assert checksums(recorded / "episodes.jsonl", house) == before


def test_records_carry_the_fingerprints_of_their_episode_and_scene(
    house: Path, recorded: Path
) -> None:
    by_id = {e.id: e for e in load_episodes(house / "episodes.json")}
    for r in lines(recorded):
        assert r["version"] == 2
        assert r["episode_fingerprint"] == by_id[r["episode_id"]].fingerprint
        assert r["scene_fingerprint"] == scene_fingerprint(house)
