"""Room-keyphrase advance precision and recall on a hand-made two-room plan."""

from __future__ import annotations

import math

import pytest
from clipnav.tools.results.room_advance import (
    entered_room,
    episode_rooms,
    point_in_polygon,
    room_advance,
    room_at,
    room_reach,
    room_types,
    sees_room,
)

# a hallway x in [0, 4], a kitchen x in [4, 8], both y in [0, 3]; a door at (4, 1.5)
SCENE = {
    "rooms": [
        {"id": "h", "type": "hallway", "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]},
        {"id": "k", "type": "kitchen", "polygon": [[4, 0], [8, 0], [8, 3], [4, 3]]},
    ],
    "doors": [{"id": "d", "rooms": ["h", "k"], "position": [4.0, 1.5], "width": 0.9}],
}


def test_point_in_polygon_by_the_even_odd_rule() -> None:
    ell = [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]  # an L
    assert point_in_polygon((0.5, 1.5), ell) and not point_in_polygon((1.5, 1.5), ell)
    assert (
        room_at((5.0, 1.0), SCENE["rooms"]) == "k" and room_at((9.0, 1.0), SCENE["rooms"]) is None
    )


def test_the_kitchen_is_seen_from_inside_or_through_its_door_in_view() -> None:
    assert sees_room((6.0, 1.0, 0.0), 2, "k", SCENE)  # in it, any camera
    assert sees_room((2.0, 1.5, 0.0), 0, "k", SCENE)  # 2 m from the door, facing it
    assert not sees_room((2.0, 1.5, math.pi), 0, "k", SCENE)  # facing away
    assert sees_room((2.0, 1.5, math.pi), 2, "k", SCENE)  # ... but the back camera faces it
    assert not sees_room((0.5, 1.5, 0.0), 0, "k", SCENE)  # 3.5 m: beyond DOOR_REACH


def record(advance_at: tuple[float, float, float] | None, poses: list[tuple[float, float]]) -> dict:
    decisions = []
    for i, (x, y) in enumerate(poses):
        d = {"step": i, "pose": [x, y, 0.0], "keyphrase_index": 0, "keyphrase": "go to the kitchen"}
        decisions.append(d)
    if advance_at is not None:
        decisions.append(
            {
                "step": len(poses),
                "pose": list(advance_at),
                "keyphrase_index": 0,
                "keyphrase": "go to the kitchen",
                "kgs": [0.9, 0.1, 0.0, 0.0],
                "advanced_to": 1,
            }
        )
    return {
        "status": "ok",
        "scene": "s",
        "episode_id": "e",
        "split": "seen",
        "decisions": decisions,
    }


def test_advances_count_correct_wrong_and_missed() -> None:
    right = episode_rooms(record((2.5, 1.5, 0.0), [(1.0, 1.0)]), SCENE, "k")
    wrong = episode_rooms(record((2.5, 1.5, math.pi), [(1.0, 1.0)]), SCENE, "k")  # facing away
    missed = episode_rooms(record(None, [(1.0, 1.0), (5.0, 1.0)]), SCENE, "k")  # in it, no advance
    assert (right.advanced, right.correct, right.opportunity) == (True, True, True)
    assert (wrong.advanced, wrong.correct, wrong.opportunity) == (True, False, False)
    assert (missed.advanced, missed.correct, missed.opportunity) == (False, False, True)
    assert episode_rooms(record(None, [(1.0, 1.0)]), SCENE, "h") is None  # no hallway keyphrase
    recs = [
        record((2.5, 1.5, 0.0), []),
        record((2.5, 1.5, math.pi), []),
        record(None, [(5.0, 1.0)]),
    ]
    out = room_advance(recs, {"s": SCENE}, {("s", "e"): "k"})["seen"]
    assert (out.episodes, out.advances, out.correct, out.opportunities) == (3, 2, 1, 2)
    assert (out.precision, out.recall) == (pytest.approx(0.5), pytest.approx(0.5))


def outcome_record(trajectory: list[list[float]], success: bool, reason: str) -> dict:
    """A finished episode of scene "s" that followed ``trajectory`` and stopped for
    ``reason`` 4 m from the goal, out of sight (unless ``success``)."""
    return {
        **record(None, [(p[0], p[1]) for p in trajectory]),
        "trajectory": trajectory,
        "metrics": {
            "success": success,
            "oracle_success": success,
            "spl": float(success),
            "ne": 4.0,
            "pl": 5.0,
            "ndtw": 0.5,
            "sdtw": 0.5 * success,
        },
        "stop": {
            "distance_to_target": 0.5 if success else 4.0,
            "success_radius": 1.5,
            "target_visible": success,
        },
        "stop_reason": "activity_grounded" if success else reason,
        "navigator": "value-map",
        "error": None,
        "timings": {"total_s": 1.0},
        "seed": 0,
    }


def test_failures_split_by_whether_they_ever_entered_the_goal_room() -> None:
    into_kitchen = [[1.0, 1.0], [4.5, 1.0], [1.0, 1.0]]  # in the kitchen on the way only
    hallway_only = [[1.0, 1.0], [3.9, 1.0]]
    recs = [
        outcome_record(into_kitchen, True, ""),
        outcome_record(into_kitchen, False, "budget"),
        outcome_record(hallway_only, False, "budget"),
        outcome_record(hallway_only, False, "activity_grounded"),
        {**outcome_record(hallway_only, False, "budget"), "status": "failed"},  # not counted
    ]
    out = room_reach(recs, {"s": SCENE}, {("s", "e"): "k"})["seen"]
    assert out.episodes == 4 and out.failures == 3
    assert out.inside == {"never_reached": 1}
    assert out.outside == {"never_reached": 1, "wrong_place": 1}
    assert entered_room({"decisions": [{"pose": [5.0, 1.0, 0.0]}]}, SCENE, "k")  # no trajectory


def test_successes_by_goal_room_type_count_ordinal_instructions_apart() -> None:
    path = [[1.0, 1.0], [5.0, 1.0]]
    plain = {**outcome_record(path, True, ""), "instruction": "Go to the kitchen."}
    counted = {**outcome_record(path, False, "budget"), "instruction": "Go to the second kitchen."}
    hall = {**outcome_record(path, False, "budget"), "episode_id": "h", "split": "unseen"}
    recs = [plain, {**plain, "metrics": {**plain["metrics"], "success": False}}, counted, hall]
    goals = {("s", "e"): "k", ("s", "h"): "h"}
    out = room_types(recs, {"s": SCENE}, goals)
    assert out == {
        "seen": {"kitchen": (1, 2), "kitchen, ordinal": (0, 1)},
        "unseen": {"hallway": (0, 1)},
    }
