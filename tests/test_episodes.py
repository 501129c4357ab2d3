"""Episode files: round trip, selection, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from clipnav.sim.geometry import Pose2D
from clipnav.tools.episodes.episode import (
    Episode,
    EpisodeError,
    Goal,
    episode_by_id,
    load_episodes,
    nearest_ids,
    save_episodes,
    select_episodes,
)


def make_episode(i: int) -> Episode:
    return Episode(
        id=f"s_{i:03d}",
        scene="s",
        split="seen",
        instruction=f"Go to the kitchen and clean the sink {i}.",
        start=Pose2D(1.0 + i, 2.0, 0.5),
        goal=Goal(
            "obj_3", "sink", "room_1", (3.0, 4.0, 0.9), (0.6, 0.5, 0.2), 0.0, 1.5, (3.0, 3.2)
        ),
        reference_path=((1.0 + i, 2.0), (2.0, 2.5), (3.0, 3.2)),
        shortest_path_length=2.5,
    )


def test_round_trip(tmp_path: Path) -> None:
    eps = [make_episode(i) for i in range(3)]
    save_episodes(tmp_path / "e.json", "s", eps)
    assert load_episodes(tmp_path / "e.json") == eps


def test_select_first_n_and_ids() -> None:
    eps = [make_episode(i) for i in range(5)]
    assert [e.id for e in select_episodes(eps, "2")] == ["s_000", "s_001"]
    assert [e.id for e in select_episodes(eps, "s_004,s_001")] == ["s_004", "s_001"]
    assert select_episodes(eps, None) == eps


def test_unknown_id_names_the_nearest_known_ids() -> None:
    eps = [make_episode(i) for i in range(12)]
    with pytest.raises(EpisodeError) as e:
        select_episodes(eps, "s_01l")
    assert str(e.value) == (
        "unknown episode id 's_01l' in the episodes file (12 episodes); nearest known ids: "
        "s_001, s_010, s_011"
    )
    with pytest.raises(EpisodeError, match=r"'x': there are no episodes in f\.json"):
        episode_by_id([], "x", "f.json")
    assert nearest_ids("s_007", [e.id for e in eps], n=2) == ["s_007", "s_000"]


def test_missing_file_says_how_to_make_one(tmp_path: Path) -> None:
    with pytest.raises(EpisodeError, match="clipnav apartment --seed N --out DIR --episodes K"):
        load_episodes(tmp_path / "none.json")


def test_missing_field_is_named(tmp_path: Path) -> None:
    d = make_episode(0).to_json()
    del d["goal"]["point"]
    (tmp_path / "e.json").write_text(
        json.dumps({"format": "clipnav-episodes", "version": 1, "scene": "s", "episodes": [d]})
    )
    with pytest.raises(
        EpisodeError,
        match=r"e.json: episode 's_000' \(episodes\[0\]\): field goal.point: is required but",
    ):
        load_episodes(tmp_path / "e.json")


def test_wrong_format_refused(tmp_path: Path) -> None:
    (tmp_path / "e.json").write_text("[]")
    with pytest.raises(EpisodeError, match="not a clipnav episodes file"):
        load_episodes(tmp_path / "e.json")


def test_empty_instruction_refused() -> None:
    with pytest.raises(EpisodeError, match="empty instruction"):
        Episode(**{**make_episode(0).__dict__, "instruction": "  "})
