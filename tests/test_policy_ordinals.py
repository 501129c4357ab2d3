"""CLIP-Nav's ordinal rule (``rank_ordinals``) on a hand-made corridor: "the second bedroom"
counts only at the second-nearest bedroom seen; a view of the first scores 0 for the choice."""

from __future__ import annotations

from typing import Any

import clipnav.navigator.policies.clip_nav as policies
import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.semantic import SemanticScorer

from tests.grids import corridor

INSTRUCTION = "Walk into the second bedroom, then make the bed."


def clip_nav(rank_ordinals: bool) -> ClipNav:
    nav = ClipNav(SemanticScorer({}, 1), ClipNavConfig(rank_ordinals=rank_ordinals))
    nav.reset(INSTRUCTION, NavContext(corridor(), np.random.default_rng(0)))
    return nav


def test_the_ordinal_keyphrase_is_known_only_with_the_option() -> None:
    assert clip_nav(True).ordinals.of == {0: 2}
    assert clip_nav(False).ordinals.of == {}
    assert clip_nav(True).needs_depth and not clip_nav(False).needs_depth


def test_only_the_second_nearest_bedroom_counts(monkeypatch: pytest.MonkeyPatch) -> None:
    nav = clip_nav(True)
    planner = Planner(nav.navmap)
    planner.plan_from(np.array([0.5, 0.5]))
    nav._start_distance = planner.distance.copy()
    where = {0: [[2.0, 0.5]], 1: [[7.0, 0.5]], 2: [[9.0, 0.5]]}  # view -> its bedroom's points

    def points(obs: Any, view: int, *args: Any, **kw: Any) -> np.ndarray:
        return np.asarray(where[view])

    monkeypatch.setattr(policies, "grounded_points", points)
    data: dict[str, Any] = {}
    kgs = np.array([0.9, 0.2, 0.1, 0.0])  # only the front view shows a bedroom: the first
    ranked, counted = nav._rank_views(None, kgs, data)  # type: ignore[arg-type]
    assert counted is None and ranked[0] == 0.0 and data["wrong_rank_views"] == ["front"]
    np.testing.assert_allclose(ranked[1:], kgs[1:])
    kgs = np.array([0.95, 0.9, 0.1, 0.0])  # now the left view shows another, farther one
    ranked, counted = nav._rank_views(None, kgs, {})  # type: ignore[arg-type]
    assert counted == 1 and ranked[0] == 0.0 and ranked[1] == 0.9
    assert nav.ordinals.chosen == {0: 1}
