"""EpisodeRecord: the line it writes is the record as before plus its version and
fingerprints; lines read back strictly; version 1 lines (no version) still read."""

from __future__ import annotations

import json
from typing import Any

import pytest
from clipnav.sim.geometry import Pose2D
from clipnav.tools.episodes.episode import Episode, Goal
from clipnav.tools.results.records import NEW_KEYS, RECORD_VERSION, EpisodeRecord, ResultsError

EPISODE = Episode(
    id="apt_000",
    scene="apt",
    split="seen",
    instruction="Go to the kitchen and clean the sink.",
    start=Pose2D(1.0, 2.0, 0.5),
    goal=Goal("obj_1", "sink", "room_1", (3.0, 4.0, 0.5), (0.6, 0.8, 0.9), 0.0, 1.5, (3.0, 3.2)),
    reference_path=((1.0, 2.0), (3.0, 3.2)),
    shortest_path_length=2.33,
)
STOP = {"distance_to_target": 0.4, "target_visible": True, "success_radius": 1.5}


def ok() -> EpisodeRecord:
    return EpisodeRecord.ok(
        EPISODE,
        navigator="clip-nav",
        seed=7,
        metrics={"success": 1.0, "spl": 0.5},
        stop_reason="activity_grounded",
        stop=STOP,
        trajectory=[[1.0, 2.0], [2.123456, 3.0000004]],
        decisions=[{"step": 0, "action": "stop"}],
        timings={"total_s": 0.2},
    )


def test_the_ok_line_is_the_old_record_plus_version_and_fingerprints() -> None:
    line = ok().with_scene_fingerprint("a" * 64).to_json()
    old_keys = ["scene", "episode_id", "split", "navigator", "status", "error", "instruction"]
    old_keys += ["metrics", "stop_reason", "stop", "trajectory", "decisions", "timings", "seed"]
    assert list(line) == ["version", *old_keys, "episode_fingerprint", "scene_fingerprint"]
    assert line["version"] == RECORD_VERSION == 2
    assert line["trajectory"] == [[1.0, 2.0], [2.1235, 3.0]]  # rounded to 0.1 mm
    assert line["error"] is None and line["instruction"] == EPISODE.instruction
    assert line["episode_fingerprint"] == EPISODE.fingerprint
    assert sorted(set(line) - set(old_keys)) == sorted(NEW_KEYS)


def test_the_failed_line_keeps_the_error_and_traceback() -> None:
    try:
        raise RuntimeError("boom")
    except RuntimeError as exc:
        line = EpisodeRecord.failed(EPISODE, navigator="random", seed=1, error=exc).to_json()
    assert line["status"] == "failed" and line["error"] == "RuntimeError: boom"
    assert line["traceback"].startswith("Traceback") and line["metrics"] is None
    assert "instruction" not in line and "stop" not in line


def test_a_line_reads_back_to_the_same_record() -> None:
    record = ok().with_scene_fingerprint("b" * 64)
    line = json.loads(json.dumps(record.to_json()))
    again = EpisodeRecord.from_json(line)
    assert again.to_json() == record.to_json()
    assert again.key == ("apt", "apt_000")


def test_a_version_1_line_reads_and_keeps_its_extra_keys() -> None:
    line: dict[str, Any] = {k: v for k, v in ok().to_json().items() if k not in NEW_KEYS}
    line["worker_deaths"] = ["SIGKILL"]
    record = EpisodeRecord.from_json(line)
    assert record.version == 1 and record.episode_fingerprint is None
    assert record.extra == {"worker_deaths": ["SIGKILL"]}
    assert record.to_json() == line  # written back as it was


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"version": 3}, "format version 3 is newer than this clipnav reads (versions 1 to 2)"),
        ({"seed": True}, "episode 'apt_000': field seed: Input should be a valid integer"),
        ({"metrics": {"spl": float("nan")}}, "field metrics.spl"),
        ({"trajectory": [[1.0]]}, "field trajectory[0]: List should have at least 2 items"),
        ({"episode_fingerprint": "xyz"}, "field episode_fingerprint: String should match"),
        ({"metrics": None}, "field metrics: an ok record needs metrics"),
        ({"stop": {"distance_to_target": -1.0}}, "field stop.distance_to_target"),
    ],
)
def test_a_bad_line_is_refused_naming_the_field(change: dict[str, Any], message: str) -> None:
    line = {**ok().to_json(), **change}
    with pytest.raises(ResultsError) as exc:
        EpisodeRecord.from_json(line, "R/episodes.jsonl:3")
    assert str(exc.value).startswith("R/episodes.jsonl:3: ")
    assert message in str(exc.value) and "\n" not in str(exc.value)
