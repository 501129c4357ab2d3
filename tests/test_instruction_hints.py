"""Direction and motion hints and the landmark word list (navigator/instructions/)."""

from __future__ import annotations

import pytest
from clipnav.navigator.instructions import (
    Breakdown,
    HintError,
    InstructionError,
    NavHint,
    NoLandmarkError,
    analyse,
    break_down,
)
from clipnav.navigator.instructions.hints import take_hints
from clipnav.navigator.instructions.landmarks import find_landmarks, preserved
from clipnav.sim.errors import ClipNavError


@pytest.mark.parametrize(
    ("clause", "parts"),
    [
        ("turn left", [("turn", "left", "turn left")]),
        ("take a hard right", [("turn", "right", "take a hard right")]),
        ("take the first right", [("turn", "right", "take the first right")]),
        ("turn around and walk", [("turn", "around", "turn around"), "and walk"]),
        # a turn with a goal leaves "go" for it; one at a place starts a new piece
        ("turn left into the office", [("turn", "left", "turn left"), "go into the office"]),
        (
            "the hallway turn left into the kitchen",
            ["the hallway", ("turn", "left", "turn left"), "go into the kitchen"],
        ),
        ("walk straight down the hall", [("straight", "ahead", "straight"), "walk down the hall"]),
        ("go upstairs", [("level", "up", "go upstairs")]),
        # stairs are landmarks: they stay, and add a level hint
        (
            "walk down the two steps",
            [("level", "down", "down the two steps"), "walk down the two steps"],
        ),
        # a side of a landmark is no turn
        ("walk to the right of the couch", ["walk to the right of the couch"]),
        ("enter the bedroom on the left", ["enter the bedroom on the left"]),
    ],
)
def test_take_hints(clause: str, parts: list[object]) -> None:
    assert take_hints(clause) == parts


@pytest.mark.parametrize(
    ("text", "landmark"),
    [
        ("Go down the stairs, turn left and wait next to the piano.", "the piano"),
        ("Walk past the dining table and stop in front of the fireplace.", "the fireplace"),
        ("Walk into the bathroom and stop.", ""),
    ],
)
def test_stop_hint_names_its_landmark(text: str, landmark: str) -> None:
    (stop,) = [h for h in break_down(text).hints if h.kind == "stop"]
    assert stop.value == landmark


def test_hint_validation_names_the_choices() -> None:
    with pytest.raises(HintError, match=r"unknown hint kind 'jump'; choose one of \['turn', "):
        NavHint("jump", "up", 0, "jump")  # type: ignore[arg-type]
    with pytest.raises(
        HintError, match=r"turn hint value 'up' is not one of \['left', 'right', 'around'\]"
    ):
        NavHint("turn", "up", 0, "turn up")
    with pytest.raises(HintError, match="keyphrase_index must be an int >= 0, got -1"):
        NavHint("stop", "", -1, "stop")
    assert isinstance(HintError("x"), ClipNavError)
    with pytest.raises(InstructionError, match="points past the 1 keyphrases"):
        Breakdown("x", "x", None, ("x",), "steps", (NavHint("stop", "", 2, "stop"),))


def test_only_directions_navigates_on_the_text() -> None:
    bd = break_down("Turn left and walk straight, then stop.")
    assert bd.keyphrase_source == "text" and bd.ac is None
    assert bd.keyphrases == ("turn left", "walk straight then stop")
    assert [(h.kind, h.value, h.keyphrase_index) for h in bd.hints] == [
        ("turn", "left", 0),
        ("straight", "ahead", 0),
        ("stop", "", 0),
    ]
    with pytest.raises(NoLandmarkError) as info:  # the NC alone still names none
        analyse("turn left and walk straight, then stop")
    assert str(info.value) == (
        "no keyphrases left in navigation component 'turn left and walk straight, then stop': "
        "it names no landmark"
    )
    assert isinstance(info.value, InstructionError)


@pytest.mark.parametrize(
    ("text", "landmarks"),
    [
        ("go to the living room next to the kitchen", ["living room", "kitchen"]),
        ("walk past the couches and the trash can", ["couches", "trash can"]),
        ("the closet on level 1", ["closet", "level 1"]),
        ("the kitchen on the first floor", ["kitchen", "first floor"]),
        ("go upstairs and turn left", []),  # a direction, not a named level
        ("step in and stop", []),
    ],
)
def test_find_landmarks(text: str, landmarks: list[str]) -> None:
    assert find_landmarks(text) == landmarks


def test_preserved_matches_whole_words() -> None:
    assert preserved("living room", ("go to the living room",))
    assert not preserved("room", ("go to the bedroom",))
    assert not preserved("living room", ("go to the living", "room"))
