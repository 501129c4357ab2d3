"""The stop threshold's rule: simulated successes of a never-stop run, by hand."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from clipnav.tools.grounding.stop_calibrate import (
    Arrival,
    StopCalibrationError,
    arrivals_of,
    choose_threshold,
    label_arrivals,
    successes,
)

EPISODES = [
    [Arrival(3, 0.3, False), Arrival(7, 0.8, True)],
    [Arrival(5, 0.6, True)],
    [Arrival(2, 0.7, False)],
    [],
]


def test_an_episode_succeeds_at_its_first_arrival_over_the_threshold() -> None:
    # t = 0.3: 0.3 (wrong), 0.6 (right), 0.7 (wrong) -> 1; t = 0.6: 0.8, 0.6 right -> 2
    assert [successes(EPISODES, t) for t in (0.3, 0.6, 0.7, 0.8, 0.9)] == [1, 2, 1, 1, 0]


def test_the_threshold_is_the_middle_of_the_best_interval() -> None:
    out = choose_threshold(EPISODES)
    assert out["threshold"] == pytest.approx((0.3 + 0.6) / 2)  # best: (0.3, 0.6]
    assert (out["successes"], out["episodes"], out["arrivals"]) == (2, 4, 4)
    assert out["table"] == [[0.3, 1], [0.6, 2], [0.7, 1], [0.8, 1]]
    # ties: the highest interval
    tied = [[Arrival(1, 0.2, True)], [Arrival(1, 0.5, True)]]
    assert choose_threshold(tied)["threshold"] == pytest.approx(0.1)  # 0.2: 2, 0.5: 1
    with pytest.raises(StopCalibrationError, match="no arrival at a candidate met"):
        choose_threshold([[Arrival(1, 0.5, False)]])


def test_arrivals_are_the_rejected_targets_with_their_evidence() -> None:
    record = {
        "decisions": [
            {"step": 0, "pose": [1.0, 2.0, 0.0]},
            {"step": 4, "pose": [3.0, 4.0, 0.0], "rejected_target": True, "evidence": 0.42},
            {"step": 5, "pose": [3.5, 4.0, 0.0], "evidence": 0.9},  # approaching, not arrived
        ]
    }
    assert arrivals_of(record) == [(4, 0.42, (3.0, 4.0))]


def run_dir(tmp_path: Path, never_stop: bool, scene: str) -> Path:
    d = tmp_path / "res"
    d.mkdir()
    nav = {"navigator": "value-map", "valuemap": {"never_stop": never_stop}}
    (d / "run.json").write_text(json.dumps({"config": {"navigator": nav}}))
    (d / "episodes.jsonl").write_text(json.dumps({"scene": scene, "episode_id": "e"}) + "\n")
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "benchmark.json").write_text(
        json.dumps({"format": "clipnav-benchmark", "version": 1, "scenes": [{"dir": scene}]})
    )
    return d


def test_a_run_that_stops_or_a_benchmark_scene_is_refused(tmp_path: Path) -> None:
    res = run_dir(tmp_path, False, "apartment_A_1100")
    with pytest.raises(StopCalibrationError, match="not a value-map run with --never-stop"):
        label_arrivals(res, tmp_path / "bench")
    (res / "run.json").write_text(
        json.dumps(
            {"config": {"navigator": {"navigator": "value-map", "valuemap": {"never_stop": True}}}}
        )
    )
    (res / "episodes.jsonl").write_text(
        json.dumps({"scene": "apartment_B_0104", "episode_id": "e"}) + "\n"
    )
    with pytest.raises(StopCalibrationError, match="apartment_B_0104 is a benchmark scene"):
        label_arrivals(res, tmp_path / "bench")


def test_arrivals_are_judged_against_the_episodes_the_benchmark_names(tmp_path: Path) -> None:
    """A benchmark of existing scenes keeps its episodes in its own directory; an
    episode there may share its id with one in the scene's episodes.json and go elsewhere.
    The arrival is judged against the benchmark's, and a record of another episode is
    refused."""
    from dataclasses import replace

    from clipnav.tools.episodes.episode import load_episodes, save_episodes

    from tests.integrity import build_house

    house = build_house(tmp_path)
    own = {e.id: e for e in load_episodes(house / "episodes.json")}
    to_bed, to_sink = own["house_000"], own["house_001"]
    swapped = replace(to_bed, goal=to_sink.goal)  # house_000, but to the sink
    bench = tmp_path / "bench"
    (bench / "episodes").mkdir(parents=True)
    save_episodes(bench / "episodes" / "house.json", "house", [swapped])
    entry = {"dir": "../house", "scene": "house", "split": "calibration"}
    manifest = {"format": "clipnav-benchmark", "version": 1, "scenes": [entry]}
    (bench / "benchmark.json").write_text(
        json.dumps({**manifest, "scenes": [{**entry, "episodes": "episodes/house.json"}]})
    )
    res = tmp_path / "res"
    res.mkdir()
    nav = {"navigator": "value-map", "valuemap": {"never_stop": True}}
    (res / "run.json").write_text(json.dumps({"config": {"navigator": nav}}))
    near_sink = {"step": 3, "pose": [1.2, 3.0, 1.57], "rejected_target": True, "evidence": 0.9}
    record = {
        "scene": "house",
        "episode_id": "house_000",
        "episode_fingerprint": swapped.fingerprint,
        "decisions": [near_sink],
    }
    (res / "episodes.jsonl").write_text(json.dumps(record) + "\n")
    assert label_arrivals(res, bench) == [[Arrival(3, 0.9, True)]]  # the sink, not the bed
    (res / "episodes.jsonl").write_text(
        json.dumps({**record, "episode_fingerprint": to_bed.fingerprint}) + "\n"
    )
    with pytest.raises(StopCalibrationError, match="house_000 of house is another episode"):
        label_arrivals(res, bench)
