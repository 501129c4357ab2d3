"""The breakdown on instructions as people write them (REVERIE and R2R-CE val_seen, scan
ac26ZMwG7aT, and the examples of the breakdown's known failures), with expected
breakdowns written by hand; property tests over every instruction of the sample files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from clipnav.navigator.instructions import BreakdownMethod, break_down, find_landmarks
from clipnav.navigator.instructions.quality import artefacts, assess

DATA = json.loads((Path(__file__).parent / "data" / "instructions_ac26ZMwG7aT.json").read_text())
SAMPLES: list[str] = DATA["reverie"] + DATA["r2rce"]

# (instruction, NC, AC, prepositions keyphrases, steps keyphrases, hints as (kind, value, index))
CASES: list[tuple[str, str, str | None, tuple[str, ...], tuple[str, ...], list[Any]]] = [
    # an activity verb of no list still starts the AC; the room stays
    (
        "go into the gym and roll the big ball on the floor",
        "go into the gym",
        "roll the big ball on the floor",
        ("go into the gym",),
        ("go into the gym",),
        [],
    ),
    (
        "go to the dining room and pickup all the objects on the table inside and bring them to me",
        "go to the dining room",
        "pickup all the objects on the table inside and bring them to me",
        ("go to the dining room",),
        ("go to the dining room",),
        [],
    ),
    # relative clauses attach to their noun; "both", "in it" go; conjuncts keep their order
    (
        "go to the hallway on level 1 that is adjacent to both a room with a grill in it and a "
        "living room that has a lit fireplace",
        "go to the hallway on level 1 that is adjacent to both a room with a grill in it and a "
        "living room that has a lit fireplace",
        None,
        (
            "go to the hallway",
            "on level 1",
            "adjacent to a room",
            "with a grill",
            "a living room",
            "with a lit fireplace",
        ),
        (
            "go to a room",
            "with a grill",
            "a living room",
            "with a lit fireplace",
            "go to level 1",
            "go to the hallway",
        ),
        [],
    ),
    # only an activity: it is its own NC and AC
    (
        "Rearrange the objects on the dining room table",
        "rearrange the objects on the dining room table",
        "rearrange the objects on the dining room table",
        ("rearrange the objects", "on the dining room table"),
        ("go to the dining room table", "rearrange the objects"),
        [],
    ),
    (
        "Clean off the couch on the porch",
        "clean off the couch on the porch",
        "clean off the couch on the porch",
        ("clean off the couch", "on the porch"),
        ("go to the porch", "clean off the couch"),
        [],
    ),
    (
        "Go to the bathroom that is adjacent to the workout room and clean the shelves",
        "go to the bathroom that is adjacent to the workout room",
        "clean the shelves",
        ("go to the bathroom", "adjacent to the workout room"),
        ("go to the workout room", "go to the bathroom"),
        [],
    ),
    (
        "Enter the restroom that has the greem marble sink in it and open the cabinet",
        "enter the restroom that has the greem marble sink in it",
        "open the cabinet",
        ("enter the restroom", "with the greem marble sink"),
        ("enter the restroom", "with the greem marble sink"),
        [],
    ),
    (
        "Go to the bathroom located across from the gym and close the ceiling vent",
        "go to the bathroom located across from the gym",
        "close the ceiling vent",
        ("go to the bathroom", "across from the gym"),
        ("go to the gym", "go to the bathroom"),
        [],
    ),
    # too long for one phrase: split at the preposition, never "go to the of the hallway"
    (
        "Go to the kitchen at the end of the hallway and pull out the dinning chair that it is "
        "by itself",
        "go to the kitchen at the end of the hallway",
        "pull out the dinning chair that it is by itself",
        ("go to the kitchen", "at the end of the hallway"),
        ("to the end of the hallway", "go to the kitchen"),
        [],
    ),
    (
        "Go to the small bathroom with a golden trash can and a picture of two humming birds and "
        "flush the toilet",
        "go to the small bathroom with a golden trash can and a picture of two humming birds",
        "flush the toilet",
        ("go to the small bathroom", "with a golden trash can", "a picture of two humming birds"),
        ("go to the small bathroom", "with a golden trash can", "a picture of two humming birds"),
        [],
    ),
    (
        "go to the dinning room between the living room and the kitchen and pull out the first "
        "chair on your right once you enter to the room",
        "go to the dinning room between the living room and the kitchen",
        "pull out the first chair on your right once you enter to the room",
        ("go to the dinning room", "between the living room", "the kitchen"),
        ("go to the living room", "go to the kitchen", "go to the dinning room"),
        [],
    ),
    # the doubled determiner of the instruction does not reach a keyphrase
    (
        "Go to the the closet on the first level and bring the shoes on the fourth space",
        "go to the the closet on the first level",
        "bring the shoes on the fourth space",
        ("go to the closet", "on the first level"),
        ("go to the first level", "go to the closet"),
        [],
    ),
    (
        'Go to the family room with "ARCADIA" above the doorway and grab the picture above the '
        "multicolored chair",
        'go to the family room with "arcadia" above the doorway',
        "grab the picture above the multicolored chair",
        ("go to the family room", "with arcadia", "above the doorway"),
        ("go to the doorway", "go to the family room", "with arcadia"),
        [],
    ),
    (
        "Go to the bathroom down the hall from the family room and turn on the sink",
        "go to the bathroom down the hall from the family room",
        "turn on the sink",
        ("go to the bathroom", "down the hall", "from the family room"),
        ("exit the family room", "go down the hall", "go to the bathroom"),
        [],
    ),
    (
        "Go to the terrace and brush down the couch",
        "go to the terrace",
        "brush down the couch",
        ("go to the terrace",),
        ("go to the terrace",),
        [],
    ),
    (
        "Go to the closet and give me the pair of blue shoes that are on the third shelf from the "
        "bottom",
        "go to the closet",
        "give me the pair of blue shoes that are on the third shelf from the bottom",
        ("go to the closet",),
        ("go to the closet",),
        [],
    ),
    # R2R-CE: directions become hints; a stop names the landmark to stop at
    (
        "Exit the bedroom and turn left. Walk straight passing the gray couch and stop near the "
        "rug.",
        "exit the bedroom and turn left. walk straight passing the gray couch and stop near "
        "the rug",
        None,
        ("exit the bedroom", "go past the gray couch", "near the rug"),
        ("exit the bedroom", "go past the gray couch", "go to the rug"),
        [("turn", "left", 1), ("straight", "ahead", 1), ("stop", "the rug", 2)],
    ),
    (
        "Go out the door. Go left. Head past couches, and up the stair. Stop by the table. ",
        "go out the door. go left. head past couches, and up the stair. stop by the table",
        None,
        ("go out the door", "head past couches", "up the stair", "by the table"),
        ("go out the door", "head past couches", "go up the stair", "go to the table"),
        [("turn", "left", 1), ("level", "up", 2), ("stop", "the table", 3)],
    ),
    # a run-on sentence: a verb after a noun starts a step
    (
        "enter the room then turn left walk straight then turn right enter the second door wait "
        "in the bathroom. ",
        "enter the room then turn left walk straight then turn right enter the second door wait "
        "in the bathroom",
        None,
        ("enter the room", "enter the second door", "in the bathroom"),
        ("enter the room", "enter the second door", "enter the bathroom"),
        [
            ("turn", "left", 1),
            ("straight", "ahead", 1),
            ("turn", "right", 1),
            ("stop", "the bathroom", 2),
        ],
    ),
    (
        "Exit the bathroom, walk down the hall and stop in the kitchen. ",
        "exit the bathroom, walk down the hall and stop in the kitchen",
        None,
        ("exit the bathroom", "walk down the hall", "in the kitchen"),
        ("exit the bathroom", "walk down the hall", "enter the kitchen"),
        [("stop", "the kitchen", 2)],
    ),
    (
        "Go out of the room an take an immediate left. When you reach the hallway, go right. The "
        "second door on the left is a powder room, go in and wait there. ",
        "go out of the room an take an immediate left. when you reach the hallway, go right. the "
        "second door on the left is a powder room, go in and wait there",
        None,
        ("go out of the room", "go to the hallway", "the second door", "a powder room"),
        ("go out of the room", "go to the hallway", "the second door", "a powder room"),
        [("turn", "left", 1), ("turn", "right", 2), ("stop", "", 4)],
    ),
    (
        "Walk into the office and turn left. Walk into the bedroom and turn left. Walk down the "
        "hall and turn left. Walk into the bathroom and stop. ",
        "walk into the office and turn left. walk into the bedroom and turn left. walk down the "
        "hall and turn left. walk into the bathroom and stop",
        None,
        (
            "walk into the office",
            "walk into the bedroom",
            "walk down the hall",
            "walk into the bathroom",
        ),
        (
            "walk into the office",
            "walk into the bedroom",
            "walk down the hall",
            "walk into the bathroom",
        ),
        [("turn", "left", 1), ("turn", "left", 2), ("turn", "left", 3), ("stop", "", 4)],
    ),
    (
        "Exit the bedroom and turn left to exit the sitting room. Turn right in the hall and enter "
        "the bathroom, which is on the left across from the first window. ",
        "exit the bedroom and turn left to exit the sitting room. turn right in the hall and enter "
        "the bathroom, which is on the left across from the first window",
        None,
        (
            "exit the bedroom",
            "exit the sitting room",
            "in the hall",
            "enter the bathroom on the left",
            "across from the first window",
        ),
        (
            "exit the bedroom",
            "exit the sitting room",
            "enter the hall",
            "go to the first window",
            "enter the bathroom on the left",
        ),
        [("turn", "left", 1), ("turn", "right", 2)],
    ),
]


@pytest.mark.parametrize(("text", "nc", "ac", "by_prep", "by_steps", "hints"), CASES)
def test_real_instructions(
    text: str,
    nc: str,
    ac: str | None,
    by_prep: tuple[str, ...],
    by_steps: tuple[str, ...],
    hints: list[Any],
) -> None:
    for method, expected in (("prepositions", by_prep), ("steps", by_steps)):
        bd = break_down(text, method=method)  # type: ignore[arg-type]
        assert (bd.nc, bd.ac) == (nc, ac)
        assert bd.keyphrases == expected, method
        assert [(h.kind, h.value, h.keyphrase_index) for h in bd.hints] == hints


def test_activity_kind_and_stop_phrase() -> None:
    assert break_down("Go to the porch and move the couch").activity_kind == "separate"
    whole = break_down("Clean off the couch on the porch")
    assert (whole.activity_kind, whole.stop_phrase) == ("whole", "clean off the couch on the porch")
    # no AC: the last stop landmark, else the last keyphrase
    route = break_down("Exit the bathroom, walk down the hall and stop in the kitchen.")
    assert (route.activity_kind, route.stop_phrase) == ("none", "the kitchen")
    plain = break_down("Walk into the office and turn left. Walk into the bathroom and stop.")
    assert plain.stop_phrase == "walk into the bathroom"


@pytest.mark.parametrize("method", ["prepositions", "steps"])
def test_every_sample_keeps_its_landmarks_grammatically(method: BreakdownMethod) -> None:
    assert len(SAMPLES) == 149 + 24
    for text in SAMPLES:
        bd = break_down(text, method=method)
        a = assess(bd, max_words=6)
        assert a.landmarks == tuple(find_landmarks(bd.nc))
        assert not a.lost, (text, bd.keyphrases)
        assert not a.artefacts, (text, a.artefacts)
        assert all(1 <= len(k.split()) <= 6 for k in bd.keyphrases)
        assert all(h.keyphrase_index <= len(bd.keyphrases) for h in bd.hints)
        if method == "prepositions":  # "steps" puts containers and references first
            assert a.in_order, (text, bd.keyphrases)


@pytest.mark.parametrize("max_words", [1, 2, 3, 4, 5])
def test_every_sample_keeps_any_word_limit_without_artefacts(max_words: int) -> None:
    for text in SAMPLES:
        for method in ("prepositions", "steps"):
            bd = break_down(text, method=method, max_words=max_words)  # type: ignore[arg-type]
            for k in bd.keyphrases:
                assert 1 <= len(k.split()) <= max_words, (text, k)
                assert artefacts(k, max_words) == [], (text, k)


@pytest.mark.parametrize(
    ("phrase", "found"),
    [
        ("go to the the closet", ["doubled determiner"]),
        ("go to the", ["dangling determiner"]),
        ("go to the of the hallway", ["dangling determiner"]),
        ("go to the bathroom that is", ["bare relative clause"]),
        ("enter the bathroom which", ["bare relative clause"]),
        ("walk into", ["dangling preposition"]),
        ("go to the very big old wooden kitchen table", ["too long"]),
        ("go to the end of the hallway", ["too long"]),
        ("go to the wooden kitchen table", []),
        ("the second door", []),
    ],
)
def test_artefacts(phrase: str, found: list[str]) -> None:
    assert artefacts(phrase, 6) == found
