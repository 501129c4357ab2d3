"""Grounding evaluation: the oracle is perfect on its own labels, constants are chance."""

from __future__ import annotations

import json

import numpy as np
import pytest
from clipnav.tools.grounding.calibrate import calibrate
from clipnav.tools.grounding.evaluate import (
    evaluate_run,
    grounding_metrics,
    oracle_score_fn,
    phrases_for,
)
from clipnav.tools.grounding.shards import load_data
from clipnav.tools.grounding.train import TrainConfig, train

from tests.grounding_fixtures import write_tiny_config, write_tiny_data


@pytest.fixture()
def data(tmp_path):
    return load_data(write_tiny_data(tmp_path / "data", train_views=40, val_views=0))


def test_phrases_cover_the_four_types(data):
    texts = {p.type: [] for p in phrases_for(data)}
    for p in phrases_for(data):
        texts[p.type].append(p.text)
    assert texts["room"] == ["the bedroom"]
    assert "the sofa" in texts["object"] and "the white plant" in texts["object+colour"]
    assert "water the white plant" in texts["activity"]


def test_oracle_is_perfect_and_a_constant_is_chance(data):
    idx = np.arange(len(data.records))
    phrases = phrases_for(data)
    oracle = grounding_metrics(oracle_score_fn(data), data, idx, phrases)
    assert oracle["object"]["auc"] == 1.0 and oracle["object"]["top1"] == 1.0
    assert oracle["object"]["phrases"] == 8  # 5 positives and 35 negatives each
    assert oracle["room"] == {  # no view in the bedroom
        "auc": None,
        "phrases": 0,
        "top1": None,
        "cases": 0,
        "per_phrase": {},
    }
    assert oracle["object"]["per_phrase"]["the sofa"] == 1.0

    def constant(i, p):
        return np.full((len(i), len(p)), 0.5)

    flat = grounding_metrics(constant, data, idx, phrases)
    assert flat["object"]["auc"] == 0.5 and flat["object"]["top1"] == 0.25


def test_calibration_of_a_perfect_scorer_separates_the_cases(data):
    def by_truth(i, p):  # the oracle's score, a perfect grounder for objects
        return oracle_score_fn(data)(i, p)

    out = calibrate(by_truth, _with_room(data))
    assert 0.0 < out["ac_threshold"] <= 0.8 and out["ac_f05"] == 1.0
    # the candidate threshold (F2) of a perfect scorer separates the cases as well
    assert 0.0 < out["candidate_threshold"] <= 0.8 and out["candidate_f2"] == 1.0
    assert out["sgs_threshold"] == pytest.approx(out["kgs_threshold"] * 0.25 / 0.6, abs=1e-4)


def _with_room(data):
    """Put the first half of the poses in the bedroom so that rooms have both cases."""
    from dataclasses import replace

    data.records = [
        replace(r, camera_room="room_1" if r.pose[0] < 4 else None) for r in data.records
    ]
    return data


def test_evaluate_run_writes_rows_for_learned_untrained_and_oracle(tmp_path):
    d = write_tiny_data(tmp_path / "data")
    cfg = TrainConfig(
        model=str(write_tiny_config(tmp_path / "m.json")),
        minutes=None,
        steps=2,
        batch=8,
        threads=None,
    )
    train(d, tmp_path / "run", cfg, progress=False)
    result = evaluate_run(tmp_path / "run", [d], tmp_path / "eval", precision="fp32")
    assert (result["precision"], result["precision_reason"]) == ("fp32", "asked for")
    assert [r["scorer"] for r in result["rows"]] == [
        "learned:run",
        "untrained",
        "semantic-oracle",
    ] * 2
    assert json.loads((tmp_path / "eval" / "grounding.json").read_text()) == result
    md = (tmp_path / "eval" / "grounding.md").read_text()
    assert "| learned:run | train |" in md
    assert md.startswith("Inference precision fp32 (asked for).\n")
