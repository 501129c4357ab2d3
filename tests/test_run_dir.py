"""RunDir: a grounder run directory's files, format and schemas."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from clipnav.navigator.scorers.run_dir import RUN_FORMAT, RunDir, RunDirError

from tests.tiny_clip import TINY_CLIP_CONFIG


def run(tmp_path: Path) -> RunDir:
    r = RunDir(tmp_path / "run")
    r.path.mkdir()
    r.write_model_config(TINY_CLIP_CONFIG)
    r.checkpoint.write_bytes(b"weights")
    return r


def test_file_names_and_the_name_results_use(tmp_path: Path) -> None:
    r = RunDir(tmp_path / "g1")
    assert [p.name for p in (r.model_config, r.checkpoint, r.state, r.card, r.thresholds)] == [
        "model.json", "model.pt", "state.pt", "card.json", "thresholds.json"
    ]  # fmt: skip
    assert r.name == "learned:g1"


def test_a_card_is_written_with_format_and_version_and_read_back(tmp_path: Path) -> None:
    r = run(tmp_path)
    r.write_card({"kind": "learned", "model": "tiny", "steps": 3, "data_scenes": ["a"]})
    card = json.loads(r.card.read_text())
    assert card["format"] == RUN_FORMAT and card["version"] == 1
    assert r.read_card() == card
    r.check()


def test_an_old_card_without_version_reads(tmp_path: Path) -> None:
    r = run(tmp_path)
    r.card.write_text(json.dumps({"format": RUN_FORMAT, "kind": "learned", "steps": 30}))
    assert r.read_card()["steps"] == 30


@pytest.mark.parametrize(
    ("card", "message"),
    [
        ({"format": "clipnav-run"}, "is not a clipnav grounder card (format 'clipnav-run'"),
        ({"format": RUN_FORMAT, "version": 2}, "format version 2 is newer than this clipnav"),
        ({"format": RUN_FORMAT, "steps": "30"}, "field steps: Input should be a valid integer"),
        ([1, 2], "holds a JSON list, not an object"),
    ],
)
def test_a_bad_card_is_refused_naming_the_file(tmp_path: Path, card: object, message: str) -> None:
    r = run(tmp_path)
    r.card.write_text(json.dumps(card))
    with pytest.raises(RunDirError) as exc:
        r.check()
    assert str(exc.value).startswith(str(r.card)) and message in str(exc.value)


def test_thresholds_out_of_range_are_refused_on_write_and_on_read(tmp_path: Path) -> None:
    r = run(tmp_path)
    with pytest.raises(RunDirError, match=r"thresholds.json: field ac_threshold: Input should"):
        r.write_thresholds({"ac_threshold": 1.5})
    assert not r.thresholds.exists()
    r.write_thresholds({"kgs_threshold": 0.3, "ac_thresholds": {"bed": 0.4}, "rule": "text"})
    assert r.read_thresholds()["ac_thresholds"] == {"bed": 0.4}
    r.thresholds.write_text(json.dumps({"sgs_threshold": True}))
    with pytest.raises(RunDirError, match=r"field sgs_threshold: .*got True"):
        r.read_thresholds()


def test_the_calibration_precision_is_a_resolved_one(tmp_path: Path) -> None:
    r = run(tmp_path)
    r.write_thresholds({"kgs_threshold": 0.3, "precision": "bf16"})
    assert r.read_thresholds()["precision"] == "bf16"
    r.thresholds.write_text(json.dumps({"kgs_threshold": 0.3, "precision": "auto"}))
    with pytest.raises(RunDirError, match=r"thresholds.json: field precision: Input should be"):
        r.read_thresholds()


def test_a_run_without_its_model_says_how_to_make_one(tmp_path: Path) -> None:
    with pytest.raises(RunDirError, match=r"lacks model.json, model.pt. Train one with"):
        RunDir(tmp_path).check()
