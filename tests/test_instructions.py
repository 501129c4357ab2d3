"""NC/AC split and keyphrase breakdown (navigator/instructions/)."""

from __future__ import annotations

import pytest
from clipnav.navigator.instructions import (
    EMPTY_MESSAGE,
    ROOM_WORDS,
    Breakdown,
    BreakdownMethod,
    InstructionError,
    break_down,
    clause_kind,
    keyphrases,
    segments,
    shorten,
    split_instruction,
)
from clipnav.navigator.instructions.llm import LLMError
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.scene import ROOM_TYPES

TOWEL = (
    "Go to the bathroom inside the second bedroom on the right and replace the towel on the "
    "towel rack"
)
STOVE = "Walk into the kitchen next to the dining room and clean the stove"
LAMP = "Go to the living room and turn off the lamp beside the sofa"
DESK = "Go to the office and wipe the desk"
BLANKET = "Enter the first bedroom on the left then fold the blue blanket on the bed."


@pytest.mark.parametrize(
    ("text", "nc", "ac"),
    [
        (
            TOWEL,
            "go to the bathroom inside the second bedroom on the right",
            "replace the towel on the towel rack",
        ),
        (STOVE, "walk into the kitchen next to the dining room", "clean the stove"),
        (LAMP, "go to the living room", "turn off the lamp beside the sofa"),
        (DESK, "go to the office", "wipe the desk"),
        (BLANKET, "enter the first bedroom on the left", "fold the blue blanket on the bed"),
    ],
)
def test_split_generator_instructions(text: str, nc: str, ac: str) -> None:
    assert split_instruction(text) == (nc, ac)


@pytest.mark.parametrize(
    ("text", "nc", "ac"),
    [
        # no conjunction: no AC
        ("Go to the kitchen", "go to the kitchen", None),
        ("walk down the hallway and turn left into the office", None, None),
        # several conjunctions: the first "and" joins navigation steps
        (
            "walk through the hall and go into the kitchen and clean the stove",
            "walk through the hall and go into the kitchen",
            "clean the stove",
        ),
        ("Go to the kitchen, then clean the stove", "go to the kitchen", "clean the stove"),
        ("go to the kitchen and then clean the stove", "go to the kitchen", "clean the stove"),
        ("go to the kitchen, clean the stove", "go to the kitchen", "clean the stove"),
        ("Go to the kitchen. Clean the stove.", "go to the kitchen", "clean the stove"),
        (
            "  GO   TO THE Kitchen   AND  Clean the STOVE!!  ",
            "go to the kitchen",
            "clean the stove",
        ),
        (
            "Please go to the office, and wipe the desk, please.",
            "go to the office",
            "wipe the desk",
        ),
        ("First, go to the kitchen and then clean it", "go to the kitchen", "clean it"),
        # the AC runs to the end; an activity before navigation stays in the NC
        (
            "go to the kitchen, pick up the cup and bring it to the table",
            "go to the kitchen",
            "pick up the cup and bring it to the table",
        ),
        (
            "open the door and go into the kitchen and wipe the counter",
            "open the door and go into the kitchen",
            "wipe the counter",
        ),
        # an "and" inside a noun phrase is not a clause boundary
        ("go to the table and chairs and clean them", "go to the table and chairs", "clean them"),
        # ambiguous verbs
        ("take a left and take the towel", "take a left", "take the towel"),
        ("turn left and turn on the lamp", "turn left", "turn on the lamp"),
        ("turn right and make the bed", "turn right", "make the bed"),
    ],
)
def test_split_edge_cases(text: str, nc: str | None, ac: str | None) -> None:
    got_nc, got_ac = split_instruction(text)
    assert got_nc == (nc if nc is not None else " ".join(text.lower().split()))
    assert got_ac == ac


def test_activity_only_instruction_is_its_own_nc() -> None:
    assert split_instruction("Clean the stove in the kitchen.") == (
        "clean the stove in the kitchen",
        "clean the stove in the kitchen",
    )
    assert break_down("Clean the stove in the kitchen").keyphrases == (
        "enter the kitchen",
        "clean the stove",
    )


@pytest.mark.parametrize(
    ("text", "method", "keyphrases"),
    [
        # the landmark from the activity's own locative, as for an activity-only instruction
        ("Go and clean the washbasin in the bathroom", "steps",
         ("enter the bathroom", "clean the washbasin")),
        ("Go and clean the washbasin in the bathroom", "prepositions",
         ("clean the washbasin", "in the bathroom")),
        ("Go there and wipe the table in the kitchen", "steps",
         ("enter the kitchen", "wipe the table")),
        ("Turn around and pick up the cup on the table", "steps",
         ("go to the table", "pick up the cup")),
        ("Go upstairs and make the bed in the bedroom", "steps",
         ("enter the bedroom", "make the bed")),
        # no locative: the robot explores on the activity alone
        ("Go and clean the washbasin", "steps", ("clean the washbasin",)),
        ("Walk forward and open the fridge", "prepositions", ("open the fridge",)),
    ],
)  # fmt: skip
def test_an_nc_without_landmark_navigates_by_the_activity(
    text: str, method: BreakdownMethod, keyphrases: tuple[str, ...]
) -> None:
    bd = break_down(text, method)
    assert bd.keyphrases == keyphrases
    assert bd.keyphrase_source == "ac" and bd.activity_kind == "separate"
    assert bd.stop_phrase == bd.ac  # the episode still ends on the activity


def test_the_nc_hints_stay_before_the_activity_keyphrases() -> None:
    bd = break_down("Go upstairs and make the bed in the bedroom")
    assert (bd.nc, bd.ac) == ("go upstairs", "make the bed in the bedroom")
    assert [(h.kind, h.value, h.keyphrase_index) for h in bd.hints] == [("level", "up", 0)]


def test_an_activity_naming_nothing_navigates_on_its_text() -> None:
    bd = break_down("Go and tidy up")
    assert (bd.keyphrases, bd.keyphrase_source, bd.stop_phrase) == (("tidy up",), "text", "tidy up")
    assert break_down("Go to the kitchen").keyphrase_source == "nc"
    with pytest.raises(InstructionError, match="unknown keyphrase source 'ac2'"):
        Breakdown("x", "x", None, ("x",), "steps", (), "ac2")  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["", "   ", "\n\t ", " . "])
def test_empty_instruction_raises(text: str) -> None:
    with pytest.raises(InstructionError) as info:
        split_instruction(text)
    assert str(info.value) == EMPTY_MESSAGE
    assert str(info.value) == (
        "instruction is empty; expected text such as 'Go to the kitchen and clean the stove'"
    )
    assert isinstance(info.value, ClipNavError)


def test_filler_only_instruction_raises() -> None:
    with pytest.raises(InstructionError, match="has only filler words"):
        split_instruction("Now, then.")


@pytest.mark.parametrize(
    ("clause", "kind"),
    [
        ("go to the kitchen", "navigation"),
        ("then walk down the hall", "navigation"),
        ("turn left into the office", "navigation"),
        ("turn off the lamp", "activity"),
        ("turn the lamp off", "activity"),
        ("pick up the cup", "activity"),
        ("take the stairs", "navigation"),
        ("take the towel", "activity"),
        ("move to the sofa", "navigation"),
        ("move the chair", "activity"),
        ("make a right", "navigation"),
        ("make the bed", "activity"),
        ("the one with the red door", "other"),
    ],
)
def test_clause_kind(clause: str, kind: str) -> None:
    assert clause_kind(clause) == kind


EXPECTED_PREPOSITIONS = {
    TOWEL: ("go to the bathroom", "inside the second bedroom"),
    STOVE: ("walk into the kitchen", "next to the dining room"),
    LAMP: ("go to the living room",),
    DESK: ("go to the office",),
    BLANKET: ("enter the first bedroom",),
}
EXPECTED_STEPS = {
    TOWEL: ("enter the second bedroom", "go to the bathroom"),
    STOVE: ("go to the dining room", "walk into the kitchen"),
    LAMP: ("go to the living room",),
    DESK: ("go to the office",),
    BLANKET: ("enter the first bedroom",),
}


@pytest.mark.parametrize("text", list(EXPECTED_PREPOSITIONS))
def test_keyphrases_by_prepositions(text: str) -> None:
    bd = break_down(text, method="prepositions")
    assert bd.keyphrases == EXPECTED_PREPOSITIONS[text]
    assert bd.method == "prepositions"


@pytest.mark.parametrize("text", list(EXPECTED_STEPS))
def test_keyphrases_by_steps(text: str) -> None:
    bd = break_down(text)  # "steps" is the default
    assert bd == Breakdown(
        instruction=text,
        nc=split_instruction(text)[0],
        ac=split_instruction(text)[1],
        keyphrases=EXPECTED_STEPS[text],
        method="steps",
    )


def test_prepositions_keep_text_order_and_preposition_with_following_phrase() -> None:
    nc = "go to the bathroom inside the second bedroom"
    assert keyphrases(nc, "prepositions") == ("go to the bathroom", "inside the second bedroom")
    assert keyphrases(
        "go to the towel rack in the bathroom inside the bedroom", "prepositions"
    ) == (
        "go to the towel rack",
        "in the bathroom",
        "inside the bedroom",
    )


def test_steps_put_containers_first_and_nest() -> None:
    assert keyphrases("go to the bathroom inside the second bedroom", "steps") == (
        "enter the second bedroom",
        "go to the bathroom",
    )
    assert keyphrases("go to the towel rack in the bathroom inside the bedroom", "steps") == (
        "enter the bedroom",
        "enter the bathroom",
        "go to the towel rack",
    )


def test_steps_paths_first_goals_after_sequential_clauses_split() -> None:
    assert keyphrases("go to the kitchen through the dining room", "steps") == (
        "go through the dining room",
        "go to the kitchen",
    )
    assert keyphrases("walk down the hallway to the kitchen", "steps") == (
        "walk down the hallway",
        "go to the kitchen",
    )
    # the turn is a navigator hint, not a CLIP phrase; "go" carries the goal on
    assert keyphrases("walk down the hallway and turn left into the office", "steps") == (
        "walk down the hallway",
        "go into the office",
    )


def test_segments_keep_verb_particles_and_sides() -> None:
    def joined(clause: str) -> list[tuple[str | None, str]]:
        return [(prep, " ".join(words)) for prep, words in segments(clause)]

    assert joined("turn left into the office") == [(None, "turn left into the office")]
    assert joined("enter the bedroom on the right") == [(None, "enter the bedroom on the right")]
    assert joined("go to the lamp on the left of the sofa") == [
        (None, "go to the lamp"),
        ("on the left of", "the sofa"),
    ]


@pytest.mark.parametrize(
    ("phrase", "n", "expected"),
    [
        ("go to the bathroom", 6, "go to the bathroom"),
        ("please now go to the bathroom", 6, "go to the bathroom"),
        ("go to the kitchen please", 6, "go to the kitchen"),
        # attachments are cut before words are
        ("inside the second bedroom on the right", 6, "inside the second bedroom"),
        ("walk past the sofa next to the window", 6, "walk past the sofa"),
        # then words farthest from the head noun
        ("go to the very big old wooden kitchen table", 6, "go to the wooden kitchen table"),
        # with a small budget the head noun wins over the lead-in
        ("go to the bathroom", 3, "to the bathroom"),
        ("go to the bathroom", 2, "the bathroom"),
        ("go to the bathroom", 1, "bathroom"),
        ("big red sofa chair", 3, "red sofa chair"),
    ],
)
def test_shorten(phrase: str, n: int, expected: str) -> None:
    out = shorten(phrase, n)
    assert out == expected
    assert len(out.split()) <= n


def test_max_words_applies_to_every_keyphrase() -> None:
    for n in (1, 2, 3, 4):
        for text in (TOWEL, STOVE, BLANKET):
            for method in ("prepositions", "steps"):
                bd = break_down(text, method=method, max_words=n)
                assert all(1 <= len(k.split()) <= n for k in bd.keyphrases), (n, bd)
    assert break_down(BLANKET, max_words=12).keyphrases == ("enter the first bedroom on the left",)


def test_bad_method_and_max_words() -> None:
    with pytest.raises(ConfigError, match=r"unknown breakdown method 'verbs'; choose one of"):
        break_down(DESK, method="verbs")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="max_words must be an int >= 1, got 0"):
        break_down(DESK, max_words=0)


def test_llm_method_without_configuration_says_what_to_set(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("CLIPNAV_LLM_MODEL", raising=False)
    with pytest.raises(LLMError, match="CLIPNAV_LLM_MODEL is not set"):
        break_down(DESK, method="llm")


def test_room_words_cover_the_scene_room_types() -> None:
    for room_type in ROOM_TYPES:
        assert ROOM_WORDS & set(room_type.split()), room_type
    assert keyphrases("go to the sofa in the living room") == (
        "enter the living room",
        "go to the sofa",
    )
    assert keyphrases("go to the towel in the cabinet") == ("go to the cabinet", "go to the towel")
