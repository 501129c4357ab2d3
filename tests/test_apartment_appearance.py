"""Randomised appearance is opt-in: default apartments stay byte-identical."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.apartment.appearance import VARIANT_FLAGS, appearance_rng, randomized_style
from clipnav.sim.apartment.styles import COLOURS, STYLES
from clipnav.sim.errors import ConfigError

DEFAULT_A0_SHA256 = "f61ae74c3b748980669025788c9b1b4262433b7034014dd0be2beb21e06bfbc8"
"""Hash of apartment A/0's files as built before appearance randomisation existed (the
fixed benchmark's first scene): a change here changes the benchmark."""


def _digest(directory: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(p for p in directory.rglob("*") if p.is_file()):
        h.update(p.relative_to(directory).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def test_default_apartment_is_byte_identical_to_the_benchmark_build(tmp_path):
    generate_apartment(ApartmentConfig(seed=0, style="A"), tmp_path / "a0")
    assert _digest(tmp_path / "a0") == DEFAULT_A0_SHA256
    assert "appearance" not in json.loads((tmp_path / "a0" / "scene.json").read_text())["extra"]


def test_random_appearance_is_deterministic_and_redraws_colours(tmp_path):
    plain = generate_apartment(ApartmentConfig(seed=3, style="A"), tmp_path / "plain")
    rand = generate_apartment(ApartmentConfig(seed=3, appearance="random"), tmp_path / "rand")
    again = generate_apartment(ApartmentConfig(seed=3, appearance="random"), tmp_path / "again")
    assert rand.name == "apartment_A_0003_rand"
    assert rand.extra["appearance"] == "random"
    assert {"living room", "kitchen", "bedroom", "bathroom"} <= {r.type for r in rand.rooms}
    assert plain.name == "apartment_A_0003" and "appearance" not in plain.extra
    assert (tmp_path / "rand" / "scene.xml").read_text() != (
        tmp_path / "plain" / "scene.xml"
    ).read_text()
    assert _digest(tmp_path / "rand") == _digest(tmp_path / "again")  # deterministic
    assert rand.to_json() == again.to_json()


def test_randomized_style_draws_named_colours_and_keeps_the_geometry():
    a = STYLES["A"]
    s = randomized_style(a, appearance_rng(5))
    assert s.name == "A"
    assert all(getattr(s, f) == getattr(a, f) for f in VARIANT_FLAGS)
    assert all(c in COLOURS for c in (*s.paints, *s.woods, *s.fabrics, *s.accents, *s.carpets))
    assert s.kitchen_pattern in ("grid", "checker", "offset")
    assert s != randomized_style(a, appearance_rng(6))
    assert s == randomized_style(a, appearance_rng(5))


def test_randomized_style_draws_every_variant_flag_both_ways():
    styles = [randomized_style(STYLES["A"], appearance_rng(s), variants=True) for s in range(40)]
    for flag in VARIANT_FLAGS:
        values = [getattr(s, flag) for s in styles]
        assert 8 <= sum(values) <= 32, flag  # even odds: 20 of 40 expected


def test_tile_pairs_are_mostly_a_colour_and_its_near_shade():
    pairs = [
        pair
        for seed in range(40)
        for s in [randomized_style(STYLES["A"], appearance_rng(seed), variants=True)]
        for pair in (s.kitchen_tiles, s.bath_floor, s.bath_wall)
    ]
    near = [max(abs(x - y) for x, y in zip(*p, strict=True)) <= 0.06 for p in pairs]
    assert 0.6 <= sum(near) / len(near) <= 0.9  # 1 - CONTRAST_TILES = 0.75 expected


def test_the_two_style_families_differ_in_every_variant_flag():
    a, b = STYLES["A"], STYLES["B"]
    assert all(getattr(a, f) != getattr(b, f) for f in VARIANT_FLAGS)
    assert (a.slim_legs, a.brass, a.wood_trim, a.classic) == (True, False, False, False)


def test_a_varied_apartment_is_named_and_marked_as_such(tmp_path):
    meta = generate_apartment(ApartmentConfig(seed=3, appearance="varied"), tmp_path / "var")
    assert meta.name == "apartment_A_0003_var" and meta.extra["appearance"] == "varied"


def test_unknown_appearance_names_the_choices():
    with pytest.raises(ConfigError, match=r"unknown appearance 'fancy'; valid appearances: "):
        ApartmentConfig(appearance="fancy")
