"""The Matterport .house records and parser (sim/importer/house.py, house_parser.py) on a
tiny hand-written house."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from clipnav.sim.importer.house import (
    REGION_LABELS,
    ROOM_TYPE_OF_LABEL,
    HouseError,
    object_id,
    room_id,
)
from clipnav.sim.importer.house_parser import load_house, parse_house

from tests import scan_fixtures as fx


def test_parses_every_record_type() -> None:
    house = parse_house(fx.house_text())
    assert (house.name, house.label) == (fx.SCAN, "house")
    assert house.bbox == ((0.0, 0.0, 0.0), (fx.W, fx.D, fx.H))
    assert [lv.index for lv in house.levels] == [0]
    assert [(r.index, r.label, r.room_type) for r in house.regions] == [
        (0, "l", "living room"),
        (1, "k", "kitchen"),
    ]
    assert house.regions[0].height == pytest.approx(fx.H)
    assert house.regions[1].bbox == ((3.5, 0.0, 0.0), (fx.W, fx.D, fx.H))
    # one portal (integer index) and one panorama (hex name), both 'P' records
    assert [(p.index, p.region0, p.region1, p.label) for p in house.portals] == [(0, 0, 1, "door")]
    assert [(p.name, p.index, p.region_index) for p in house.panoramas] == [
        ("0123456789abcdef0123456789abcdef", 0, 0)
    ]
    assert house.panoramas[0].position == (1.0, 2.5, 1.5)
    assert len(house.surfaces) == 1 and len(house.vertices) == 4 and house.n_images == 1
    assert [c.mapping_name for c in house.categories] == ["couch", "dining table", "wall"]
    assert [c.mpcat40_name for c in house.categories] == ["sofa", "table", "wall"]
    assert [s.object_index for s in house.segments] == [0, 1, 2]


def test_object_box_position_size_and_yaw() -> None:
    house = parse_house(fx.house_text())
    table = house.object(fx.TABLE_INDEX)
    assert house.category_name(table) == "dining table"
    position, size, yaw = table.gravity_box()
    assert position == pytest.approx(fx.TABLE[0])
    assert size == pytest.approx(fx.TABLE[1], abs=1e-6)
    assert yaw == pytest.approx(fx.TABLE_YAW, abs=1e-6)
    # a0 x a1 = a2: corners of the table are its centre +- the rotated half sizes
    corners = table.corners()
    assert corners[:, 2].min() == pytest.approx(0.0) and corners[:, 2].max() == pytest.approx(0.75)
    c, s = math.cos(fx.TABLE_YAW), math.sin(fx.TABLE_YAW)
    expected = np.array(fx.TABLE[0][:2]) + 0.6 * np.array([c, s]) + 0.4 * np.array([-s, c])
    assert np.min(np.linalg.norm(corners[:, :2] - expected, axis=1)) == pytest.approx(0, abs=1e-6)


def test_vertical_box_axis_is_found_whatever_its_index() -> None:
    """The wall object's a0 is +y and a1 is +z: its height is r1, its yaw along +y."""
    house = parse_house(fx.house_text())
    wall = house.object(fx.WALL_INDEX)
    _, size, yaw = wall.gravity_box()
    assert size == pytest.approx((5.0, 0.04, 2.6))
    assert yaw == pytest.approx(math.pi / 2)
    assert house.is_structural(wall) and not house.is_structural(house.object(fx.SOFA_INDEX))


def test_region_polygon_from_surface_else_bbox_counter_clockwise() -> None:
    house = parse_house(fx.house_text())
    poly0 = house.region_polygon(house.regions[0])  # from the S/V records
    assert poly0.tolist() == [[0, 0], [3.5, 0], [3.5, 5], [0, 5]]
    poly1 = house.region_polygon(house.regions[1])  # no surface: the bbox
    assert poly1.tolist() == [[3.5, 0], [6, 0], [6, 5], [3.5, 5]]
    text = fx.house_text().replace("V 1 0 f", "V 9 0 f")  # reorder: still CCW after fix
    lines = text.splitlines()
    v = [i for i, line in enumerate(lines) if line.startswith("V ")]
    lines[v[0] : v[-1] + 1] = reversed(lines[v[0] : v[-1] + 1])
    poly = parse_house("\n".join(lines)).region_polygon(house.regions[0])
    x, y = poly[:, 0], poly[:, 1]
    assert float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0


def test_label_tables_follow_formats_and_map_to_clipnav_room_types() -> None:
    assert REGION_LABELS["j"] == "laundry room" and REGION_LABELS["f"] == "family room"
    assert REGION_LABELS["t"] == "toilet" and ROOM_TYPE_OF_LABEL["t"] == "bathroom"
    clipnav = {"a": "bathroom", "b": "bedroom", "d": "dining room", "h": "hallway",
               "k": "kitchen", "l": "living room", "o": "office"}  # fmt: skip
    for letter, kind in clipnav.items():
        assert ROOM_TYPE_OF_LABEL[letter] == kind
    assert ROOM_TYPE_OF_LABEL["c"] == "closet" and ROOM_TYPE_OF_LABEL["-"] == "unlabeled room"
    assert room_id(3) == "room_3" and object_id(17) == "obj_17"


def test_trailing_padding_may_be_missing() -> None:
    text = "\n".join(
        " ".join(line.split()[:-5]) if line.startswith(("L ", "O ")) else line
        for line in fx.house_text().splitlines()
    )
    house = parse_house(text)
    assert house.object(fx.TABLE_INDEX).radii == pytest.approx((0.6, 0.4, 0.375))


def test_errors_name_the_line_and_the_problem(tmp_path: Path) -> None:
    with pytest.raises(HouseError, match=r"not a Matterport .house file.*'ASCII 1.1'"):
        parse_house("PLY\nH x\n", source="bad.house")
    lines = fx.house_text().splitlines()
    bad = [*lines[:16], "O 0 0 zero 1 2 3", *lines[17:]]
    with pytest.raises(HouseError, match=r"bad.house:17: O record needs >= 16 fields"):
        parse_house("\n".join(bad), source="bad.house")
    bad = [line.replace("O 1 1 1", "O 1 1 x") for line in lines]
    with pytest.raises(HouseError, match=r":\d+: field 3 of O record is not an integer"):
        parse_house("\n".join(bad))
    with pytest.raises(HouseError, match=r"announces 3 objects but the file has 2"):
        parse_house("\n".join(line for line in lines if not line.startswith("O 2")))
    with pytest.raises(HouseError, match=r"unknown record type 'X'"):
        parse_house("\n".join([*lines, "X 1 2 3"]))
    with pytest.raises(HouseError, match=r"no .house file at"):
        load_house(tmp_path / "missing.house")
    with pytest.raises(HouseError, match=r"no object 7 in house .* \(3 objects, 0..2\)"):
        parse_house(fx.house_text()).object(7)


def test_load_house_reads_a_file(tmp_path: Path) -> None:
    house = load_house(fx.write_house(tmp_path / "x.house"))
    assert len(house.objects) == 3
