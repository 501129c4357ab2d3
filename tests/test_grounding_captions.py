"""Captions and ground truth of a hand-built view."""

from __future__ import annotations

import numpy as np
from clipnav.tools.grounding.captions import (
    captions,
    content_of,
    plausible_keys,
    sample_caption,
    sample_caption_keys,
)
from clipnav.tools.grounding.labels import Query, Thing, ViewRecord, label_shares, shows

THINGS = {
    "room_1": Thing("room_1", "room", "bedroom"),
    "room_2": Thing("room_2", "room", "office"),
    "obj_1": Thing("obj_1", "object", "bed", ("blue",)),
    "obj_2": Thing("obj_2", "object", "plant", ("green",)),
    "obj_3": Thing("obj_3", "object", "sofa", ("orange",)),
}


def _view(room: str | None, shares: dict[str, float]) -> ViewRecord:
    return ViewRecord("s", "front", (0.0, 0.0, 0.0), room, shares)


def test_captions_of_a_bedroom_view_equal_the_hand_written_ones():
    view = _view("room_1", {"room_1": 0.3, "obj_1": 0.2, "obj_2": 0.01})
    content = content_of(view, THINGS)
    assert content.room == "bedroom"
    assert content.objects == (("bed", ("blue",)),)  # the plant covers 1 %: too little
    assert captions(content) == [
        "the bedroom",
        "a bedroom",
        "bedroom",
        "a photo of the bedroom",
        "inside the bedroom",
        "the bed",
        "a bed",
        "a bedroom with a bed",
        "the bed in the bedroom",
        "make the bed",
        "the blue bed",
        "a blue bed",
        "a bedroom with a blue bed",
        "the blue bed in the bedroom",
        "make the blue bed",
    ]


def test_articles_and_the_room_seen_through_a_door():
    view = _view(None, {"room_2": 0.4, "obj_3": 0.1})  # camera outside every room polygon
    content = content_of(view, THINGS)
    assert content.room == "office"
    texts = captions(content)
    assert (
        "an office" in texts
        and "an orange sofa" in texts
        and "an office with an orange sofa" in texts
    )
    rng = np.random.default_rng(0)
    drawn = {sample_caption(content, rng) for _ in range(200)}
    assert drawn <= set(texts) and len(drawn) > 5


def test_through_doors_names_the_room_seen_through_a_door_too():
    # in the bedroom, looking through its door into the office (its floor and ceiling
    # 30 % of the view: shown, as the ground truth counts it); a 10 % glimpse is not
    view = _view("room_1", {"room_1": 0.2, "room_2": 0.3, "obj_1": 0.1})
    assert shows(view, THINGS, Query("room", "office")) is True
    plain = content_of(view, THINGS)
    assert plain.room == "bedroom" and plain.through == () and "the office" not in captions(plain)
    content = content_of(view, THINGS, through_doors=True)
    assert content.room == "bedroom" and content.through == ("office",)
    texts = captions(content)
    assert texts[:10] == [
        "the bedroom", "a bedroom", "bedroom", "a photo of the bedroom", "inside the bedroom",
        "the office", "an office", "office", "a photo of the office", "inside the office",
    ]  # fmt: skip
    assert "a bedroom with a bed" in texts and "an office with a bed" not in texts
    rng = np.random.default_rng(0)
    drawn = [sample_caption(content, rng) for _ in range(400)]
    assert {"the office", "the bedroom"} <= set(drawn) and set(drawn) <= set(texts)
    glimpse = _view("room_1", {"room_1": 0.2, "room_2": 0.1})
    assert content_of(glimpse, THINGS, through_doors=True).through == ()
    same = _view("room_1", {"room_1": 0.2, "room_3": 0.3})  # another bedroom: named once
    things = {**THINGS, "room_3": Thing("room_3", "room", "bedroom")}
    assert content_of(same, things, through_doors=True).through == ()


def test_a_view_with_nothing_labelled_has_no_caption():
    content = content_of(_view(None, {}), THINGS)
    assert captions(content) == []
    assert sample_caption(content, np.random.default_rng(0)) is None


def test_ground_truth_is_three_valued():
    view = _view("room_1", {"room_1": 0.3, "room_2": 0.01, "obj_1": 0.2, "obj_2": 0.01})
    assert shows(view, THINGS, Query("room", "bedroom")) is True  # the camera's room
    assert shows(view, THINGS, Query("room", "office")) is None  # a glimpse: neither
    assert shows(view, THINGS, Query("room", "kitchen")) is False
    wall = _view("room_1", {"room_1": 0.02})  # a bare wall of the bedroom: shows no room
    assert shows(wall, THINGS, Query("room", "bedroom")) is None
    assert shows(wall, THINGS, Query("room", "office")) is False
    assert content_of(wall, THINGS).room == "bedroom"  # captions say where the camera is
    assert shows(view, THINGS, Query("object", "bed", "blue")) is True
    assert shows(view, THINGS, Query("object", "bed", "red")) is False
    assert shows(view, THINGS, Query("object", "plant")) is None
    assert shows(view, THINGS, Query("object", "sofa")) is False


def test_label_shares_count_pixels_per_thing():
    seg = np.full((1, 4, 5), -1, dtype=np.int32)
    seg[0, :2, :] = 7  # 10 of 20 pixels: geom 7 (room_1)
    seg[0, 2, :2] = 3  # 2 pixels: geom 3 (obj_1)
    seg[0, 3, 0] = 4  # 1 pixel: geom 4, also obj_1
    seg[0, 3, 1] = 9  # unlabelled geom
    assert label_shares(seg, {7: "room_1", 3: "obj_1", 4: "obj_1"}) == [
        {"obj_1": 0.15, "room_1": 0.5}
    ]


ROOMS_AND_COUNTER = {
    "room_d": Thing("room_d", "room", "dining room"),
    "room_k": Thing("room_k", "room", "kitchen"),
    "obj_c": Thing("obj_c", "object", "counter", ("white",), "room_k"),
    "obj_t": Thing("obj_t", "object", "dining table", ("brown",), "room_d"),
}


def test_a_kitchen_counter_seen_from_the_dining_room_is_paired_with_the_kitchen():
    glimpse = _view("room_d", {"room_d": 0.3, "room_k": 0.05, "obj_c": 0.1, "obj_t": 0.2})
    content = content_of(glimpse, ROOMS_AND_COUNTER, through_doors=True)
    assert content.objects == (("dining table", ("brown",)), ("counter", ("white",)))
    assert content.homes == (("dining room",), ())  # the kitchen shows too little to name
    texts = captions(content)
    assert "the counter" in texts and "the dining table in the dining room" in texts
    assert not any("counter in" in t or "with a counter" in t for t in texts)
    through = _view("room_d", {"room_d": 0.3, "room_k": 0.2, "obj_c": 0.1})
    texts = captions(content_of(through, ROOMS_AND_COUNTER, through_doors=True))
    assert "the counter in the kitchen" in texts and "a kitchen with a white counter" in texts
    assert "the counter in the dining room" not in texts


def test_a_drawn_caption_says_what_it_claims():
    view = _view("room_d", {"room_d": 0.3, "room_k": 0.2, "obj_c": 0.1})
    content = content_of(view, ROOMS_AND_COUNTER, through_doors=True)
    rng = np.random.default_rng(0)
    drawn = [sample_caption_keys(content, rng) for _ in range(300)]
    claims = {text: keys for text, keys in drawn}  # type: ignore[misc]
    assert claims["the kitchen"] == ("room:kitchen",) and claims["a dining room"] == (
        "room:dining room",
    )
    assert claims["the white counter"] == ("object:counter:white",)
    assert claims["the counter in the kitchen"] == ("room:kitchen", "object:counter")
    rng = np.random.default_rng(0)
    assert [sample_caption(content, rng) for _ in range(300)] == [t for t, _ in drawn]


def test_plausible_keys_are_those_the_ground_truth_does_not_call_false():
    view = _view("room_d", {"room_d": 0.3, "room_k": 0.001, "obj_c": 0.004, "obj_t": 0.2})
    assert plausible_keys(view, ROOMS_AND_COUNTER) == {
        "room:dining room",  # the camera's room; the kitchen's 0.1 % counts as absent
        "object:counter",  # 0.4 %: a little of it, neither shown nor absent
        "object:counter:white",
        "object:dining table",
        "object:dining table:brown",
    }
    wall = _view("room_d", {})  # a bare wall: its room is still not false
    assert plausible_keys(wall, ROOMS_AND_COUNTER) == {"room:dining room"}
