"""Room evidence fused over seen cells and decisions, by hand."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.coverage import Footprint
from clipnav.navigator.mapping.rooms import RoomConfig, RoomEvidence, view_evidence
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import ValueMapConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.errors import ConfigError

from tests.grids import corridor


def fp(cells: list[int], conf: list[float]) -> Footprint:
    return Footprint(np.array(cells, dtype=np.int64), np.array(conf, dtype=np.float64))


def test_view_evidence_is_the_confidence_weighted_mean_over_the_footprint() -> None:
    value = np.array([[0.2, 0.8], [0.4, 0.0]])
    e = view_evidence(value, [fp([0, 1], [1.0, 3.0]), fp([2, 3], [0.0, 0.0]), fp([], [])])
    assert e == pytest.approx([(0.2 * 1 + 0.8 * 3) / 4, 0.0, 0.0])  # 0.65


def test_the_evidence_must_hold_on_consecutive_decisions() -> None:
    rooms = RoomEvidence(RoomConfig(room_decisions=2))
    assert [rooms.observe(e, 0.6) for e in (0.7, 0.5, 0.7, 0.7, 0.9)] == [
        False,
        False,
        False,
        True,
        True,
    ]
    rooms.reset()
    assert not rooms.observe(0.9, 0.6)
    with pytest.raises(ConfigError, match="room_decisions must be >= 1, got 0"):
        RoomConfig(room_decisions=0)


def test_one_high_frame_over_cells_seen_low_does_not_decide_the_room() -> None:
    config = ValueMapConfig(rooms=RoomConfig(fuse_rooms=True))
    nav = ValueMapNavigator(SemanticScorer({}, 1), ClipNavConfig(), config)
    nav.reset(
        "Go to the kitchen and open the fridge.", NavContext(corridor(), np.random.default_rng(0))
    )
    prints = [fp([10, 11, 12], [1.0, 1.0, 1.0])] + [fp([], [])] * 3
    s = nav.state
    col = s.values.index(nav.phrase)
    earlier = np.zeros((4, len(s.phrases)))
    earlier[0, col] = 0.2  # an earlier look: not the kitchen
    s.values.update(prints, earlier)
    now = np.zeros((4, len(s.phrases)))
    now[0, col] = 0.9  # one frame: the kitchen (it alone would pass 0.6)
    s.values.update(prints, now)
    s.prints = prints
    data: dict[str, object] = {}
    room = s.room_evidence(nav.phrase, 0, data)
    # fused by confidence: (1 * 0.2 + 1 * 0.9) / 2 = 0.55 over the three cells
    assert room == pytest.approx([0.55, 0.0, 0.0, 0.0])
    assert data["room_evidence"] == pytest.approx([0.55, 0.0, 0.0, 0.0])
    assert not s.rooms.observe(float(room.max()), 0.6)
    assert RoomEvidence().observe(float(now[:, col].max()), 0.6)  # the frame rule would
