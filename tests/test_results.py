"""Results store: durability, resume after a kill, failed episodes, config refusal."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from clipnav.tools.results import store as results
from clipnav.tools.results.store import (
    EPISODES_FILE,
    RUN_FILE,
    ResultsError,
    ResultsStore,
    failed_record,
    fingerprint,
    read_records,
)

CONFIG: dict[str, Any] = {
    "navigator": {"name": "clip-nav", "config": {"threshold": 0.5, "max_steps": 20}},
    "scorer": "clip",
    "seed": 0,
    "episodes": "apt_0/episodes.json",
    "workers": 2,
}


def ok_record(episode_id: str, scene: str = "apt_0", split: str = "seen") -> dict[str, Any]:
    return {
        "scene": scene,
        "episode_id": episode_id,
        "split": split,
        "navigator": "clip-nav",
        "status": "ok",
        "error": None,
        "metrics": {"success": True, "oracle_success": True, "spl": 1.0, "ne": 0.2, "pl": 3.0,
                    "ndtw": 0.9, "sdtw": 0.9},
        "trajectory": [[0.0, 0.0], [1.0, 0.0]],
        "decisions": [{"step": 0, "view": "front"}],
        "timings": {"total_s": 1.5},
        "seed": 0,
    }  # fmt: skip


def lines(directory: Path) -> list[str]:
    return (directory / EPISODES_FILE).read_text().splitlines()


def test_new_directory_writes_run_json(tmp_path: Path) -> None:
    store = ResultsStore(tmp_path / "run", CONFIG)
    run = json.loads((tmp_path / "run" / RUN_FILE).read_text())
    assert run["format"] == "clipnav-run" and run["config"] == CONFIG
    assert run["fingerprint"] == store.fingerprint == fingerprint(CONFIG)
    assert len(store.fingerprint) == 64
    assert store.records() == [] and store.done_ids() == set()


def test_resume_after_kill_mid_write(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    d = tmp_path / "run"
    store = ResultsStore(d, CONFIG)
    for eid in ("e1", "e2", "e3"):
        store.append(ok_record(eid))
    # the process dies halfway through writing the 4th line: no newline, invalid JSON
    with open(d / EPISODES_FILE, "a") as f:
        f.write('{"scene": "apt_0", "episode_id": "e4", "sta')
    with caplog.at_level(logging.WARNING, logger="clipnav.tools.results.store"):
        resumed = ResultsStore(d, CONFIG)
    assert "partial last line" in caplog.text
    assert resumed.done_ids() == {("apt_0", "e1"), ("apt_0", "e2"), ("apt_0", "e3")}
    # the partial tail is gone, the three finished records are intact
    assert (d / EPISODES_FILE).read_text().endswith("\n")
    assert [json.loads(x)["episode_id"] for x in lines(d)] == ["e1", "e2", "e3"]
    resumed.append(ok_record("e4"))
    assert [json.loads(x)["episode_id"] for x in lines(d)] == ["e1", "e2", "e3", "e4"]
    assert len(ResultsStore(d, CONFIG).records()) == 4


def test_complete_json_without_newline_counts_as_uncommitted(tmp_path: Path) -> None:
    d = tmp_path / "run"
    ResultsStore(d, CONFIG).append(ok_record("e1"))
    with open(d / EPISODES_FILE, "a") as f:
        f.write(json.dumps(ok_record("e2")))  # killed before the newline reached the disk
    assert ResultsStore(d, CONFIG).done_ids() == {("apt_0", "e1")}


def test_read_records_skips_partial_line_without_truncating(tmp_path: Path) -> None:
    d = tmp_path / "run"
    ResultsStore(d, CONFIG).append(ok_record("e1"))
    with open(d / EPISODES_FILE, "a") as f:
        f.write('{"scene": "apt')
    size = (d / EPISODES_FILE).stat().st_size
    assert [r["episode_id"] for r in read_records(d)] == ["e1"]
    assert (d / EPISODES_FILE).stat().st_size == size


def test_corrupt_middle_line_is_an_error(tmp_path: Path) -> None:
    d = tmp_path / "run"
    store = ResultsStore(d, CONFIG)
    store.append(ok_record("e1"))
    with open(d / EPISODES_FILE, "a") as f:
        f.write("not json\n")
    with pytest.raises(ResultsError, match=rf"{EPISODES_FILE}:2 is not valid JSON"):
        ResultsStore(d, CONFIG)


def test_failed_episode_is_recorded_and_counted(tmp_path: Path) -> None:
    d = tmp_path / "run"
    store = ResultsStore(d, CONFIG)
    store.append(ok_record("e1"))

    def explode() -> None:
        raise RuntimeError("renderer lost its context")

    try:
        explode()
    except RuntimeError as exc:
        rec = failed_record(scene="apt_0", episode_id="e2", split="seen", navigator="clip-nav",
                            seed=0, error=exc, timings={"total_s": 0.1})  # fmt: skip
    store.append(rec)
    stored = json.loads(lines(d)[1])
    assert stored["status"] == "failed" and stored["metrics"] is None
    assert stored["error"] == "RuntimeError: renderer lost its context"
    assert "Traceback" in stored["traceback"] and "explode" in stored["traceback"]
    assert store.counts() == {"ok": 1, "failed": 1}
    assert [r["episode_id"] for r in store.ok_records()] == ["e1"]
    assert [r["episode_id"] for r in store.records() if r["status"] == "failed"] == ["e2"]
    # not retried by default ...
    assert ResultsStore(d, CONFIG).done_ids() == {("apt_0", "e1"), ("apt_0", "e2")}
    # ... but with retry_failed, and a successful retry replaces the failure
    retry = ResultsStore(d, CONFIG, retry_failed=True)
    assert retry.done_ids() == {("apt_0", "e1")}
    retry.append(ok_record("e2"))
    again = ResultsStore(d, CONFIG)
    assert again.counts() == {"ok": 2, "failed": 0}
    assert len(lines(d)) == 3  # append-only: the failure line is still in the file


def test_different_config_is_refused_with_the_differing_keys(tmp_path: Path) -> None:
    d = tmp_path / "run"
    ResultsStore(d, CONFIG)
    other = json.loads(json.dumps(CONFIG))
    other["navigator"]["config"]["threshold"] = 0.7
    other["scorer"] = "oracle"
    with pytest.raises(ResultsError) as info:
        ResultsStore(d, other)
    msg = str(info.value)
    assert "navigator.config.threshold: 0.5 -> 0.7" in msg
    assert 'scorer: "clip" -> "oracle"' in msg
    assert "seed" not in msg.split("differing keys")[1]
    assert "another --out" in msg


def test_added_key_is_reported_as_absent(tmp_path: Path) -> None:
    d = tmp_path / "run"
    ResultsStore(d, CONFIG)
    with pytest.raises(ResultsError, match='split: <absent> -> "unseen"'):
        ResultsStore(d, {**CONFIG, "split": "unseen"})


def test_ignored_keys_may_change_on_resume(tmp_path: Path) -> None:
    d = tmp_path / "run"
    ResultsStore(d, CONFIG).append(ok_record("e1"))
    resumed = ResultsStore(d, {**CONFIG, "workers": 8, "progress": False})
    assert resumed.done_ids() == {("apt_0", "e1")}
    # a tuple and a list of the same numbers are the same config
    assert fingerprint({"a": (1, 2)}) == fingerprint({"a": [1, 2]})


def test_append_fsyncs_after_flushing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "run"
    store = ResultsStore(d, CONFIG)
    seen: list[int] = []
    real_fsync = os.fsync

    def spy(fd: int) -> None:
        # the line must already be out of Python's buffer when fsync is asked for it
        seen.append(len(lines(d)))
        real_fsync(fd)

    monkeypatch.setattr(results.os, "fsync", spy)
    store.append(ok_record("e1"))
    store.append(ok_record("e2"))
    assert seen == [1, 2]


def test_duplicate_ok_append_is_refused(tmp_path: Path) -> None:
    store = ResultsStore(tmp_path / "run", CONFIG)
    store.append(ok_record("e1"))
    with pytest.raises(ResultsError, match="already has an ok record"):
        store.append(ok_record("e1"))
    store.append(ok_record("e1", scene="apt_1"))  # same id in another scene is another key
    assert len(store.records()) == 2


def test_invalid_records_are_refused(tmp_path: Path) -> None:
    store = ResultsStore(tmp_path / "run", CONFIG)
    rec = ok_record("e1")
    del rec["timings"]
    with pytest.raises(ResultsError, match=r"episode 'e1': field timings: is required but missing"):
        store.append(rec)
    with pytest.raises(ResultsError, match=r"field status: Input should be 'ok' or 'failed'"):
        store.append({**ok_record("e1"), "status": "done"})
    with pytest.raises(ResultsError, match="field metrics: an ok record needs metrics"):
        store.append({**ok_record("e1"), "metrics": None})
    assert not (tmp_path / "run" / EPISODES_FILE).exists()


def test_numpy_values_are_serialised(tmp_path: Path) -> None:
    d = tmp_path / "run"
    store = ResultsStore(d, CONFIG)
    rec = ok_record("e1")
    rec["trajectory"] = np.array([[0.0, 0.0], [0.5, 1.5]], dtype=np.float32)
    rec["seed"] = np.int64(3)
    store.append(rec)
    stored = json.loads(lines(d)[0])
    assert stored["trajectory"] == [[0.0, 0.0], [0.5, 1.5]] and stored["seed"] == 3


def test_episodes_without_run_json_are_refused(tmp_path: Path) -> None:
    d = tmp_path / "run"
    d.mkdir()
    (d / EPISODES_FILE).write_text(json.dumps(ok_record("e1")) + "\n")
    with pytest.raises(ResultsError, match="does not, so it is unknown which run"):
        ResultsStore(d, CONFIG)
