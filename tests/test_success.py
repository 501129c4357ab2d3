"""The success condition as habitat-lab and VLN-CE compare: distance < radius."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.episodes.episode import Goal
from clipnav.tools.evaluation.success import SuccessChecker
from clipnav.tools.results.metrics import episode_metrics
from clipnav.tools.results.records import EpisodeRecord
from clipnav.tools.results.taxonomy import outcome, stop_block

from tests.scenes import write_house

# the bed of the test house with a footprint of exact binary halves: x in [6, 8]
BED = Goal("obj_2", "bed", "room_2", (7.0, 2.0, 0.25), (2.0, 1.0, 0.5), 0.0, 1.5, (5.0, 2.0))
POINT = Goal(None, None, None, (2.0, 2.0, 0.0), (0.0, 0.0, 0.0), 0.0, 1.5, (2.0, 2.0))


@pytest.fixture(scope="module")
def checker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SuccessChecker]:
    d: Path = write_house(tmp_path_factory.mktemp("success") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        env.reset(seed=0)  # geometry placed (mj_forward) for the visibility rays
        yield SuccessChecker(env.scene, env.data)


def test_a_stop_at_exactly_the_radius_is_not_a_success(checker: SuccessChecker) -> None:
    at_radius, inside = np.array([4.5, 2.0]), np.array([4.75, 2.0])  # 1.5 m and 1.25 m
    assert checker.distance(at_radius, BED) == 1.5
    assert checker.visible(at_radius, BED) and checker.visible(inside, BED)
    assert checker.at(at_radius, BED) is False
    assert checker.at(inside, BED) is True
    assert checker.distance(np.array([3.5, 2.0]), POINT) == 1.5
    assert not checker.at(np.array([3.5, 2.0]), POINT)
    assert checker.at(np.array([3.4999, 2.0]), POINT)


def test_oracle_success_is_strict_too(checker: SuccessChecker) -> None:
    touching = np.array([[2.0, 2.0], [3.0, 2.0], [4.5, 2.0], [3.0, 2.0]])  # reaches 1.5 m
    assert not checker.ever(touching, BED)
    assert checker.ever(np.vstack([touching, [[4.75, 2.0]]]), BED)


def test_metrics_and_outcome_of_a_stop_at_the_radius(checker: SuccessChecker) -> None:
    trajectory = np.array([[3.0, 2.0], [4.5, 2.0]])
    stop = trajectory[-1]
    success = checker.at(stop, BED)
    oracle = success or checker.ever(trajectory, BED)
    m = episode_metrics(success, oracle, trajectory, [[3.0, 2.0], [5.0, 2.0]], 2.0, 0.5)
    assert (m["success"], m["oracle_success"], m["spl"], m["sdtw"]) == (False, False, 0.0, 0.0)
    record = EpisodeRecord(
        scene="house",
        episode_id="e",
        split="seen",
        navigator="clip-nav",
        status="ok",
        seed=0,
        metrics=m,
        stop_reason="activity_grounded",
        stop=stop_block(checker.distance(stop, BED), checker.visible(stop, BED), 1.5),
    )
    assert outcome(record) == "near_short"  # stopped at 1.5 m, the target in view
