"""Nearness relations: the head and the landmark of an activity."""

from __future__ import annotations

from clipnav.navigator.instructions.relations import head_of, relation_of


def test_head_of_a_phrase_is_the_part_before_its_first_preposition() -> None:
    assert head_of("water the plant beside the dining table") == "water the plant"
    assert head_of("hang a fresh towel on the silver towel rack") == "hang a fresh towel"
    assert head_of("open the cabinet") == "open the cabinet"


def test_relation_of_splits_a_nearness_relation_only() -> None:
    assert relation_of("water the plant beside the blanket") == ("water the plant", "the blanket")
    assert relation_of("wipe the counter next to the stove") == ("wipe the counter", "the stove")
    assert relation_of("hang a fresh towel on the silver towel rack") is None  # "on": support
    assert relation_of("turn off the white lamp") is None
