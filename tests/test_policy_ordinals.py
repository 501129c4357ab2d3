"""CLIP-Nav's ordinal rule (``rank_ordinals``) on a hand-made corridor: "the second bedroom"
counts only at the second-nearest bedroom seen; a view of the first scores 0 for the choice.
And `eval --rank-ordinals` on the test house: the option alone renders the depth it reads."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import clipnav.navigator.policies.clip_nav as policies
import numpy as np
import pytest
from clipnav.navigator.base import NavContext
from clipnav.navigator.mapping.planning import Planner
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.episode import save_episodes

from tests.grids import corridor
from tests.scenes import house_episodes, write_house

INSTRUCTION = "Walk into the second bedroom, then make the bed."


def clip_nav(rank_ordinals: bool) -> ClipNav:
    nav = ClipNav(
        SemanticScorer({}, 1),
        ClipNavConfig(continuous=ContinuousConfig(rank_ordinals=rank_ordinals)),
    )
    nav.reset(INSTRUCTION, NavContext(corridor(), np.random.default_rng(0)))
    return nav


def test_the_ordinal_keyphrase_is_known_only_with_the_option() -> None:
    assert clip_nav(True).state.ordinals.of == {0: 2}
    assert clip_nav(False).state.ordinals.of == {}
    assert clip_nav(True).needs_depth and not clip_nav(False).needs_depth


def test_only_the_second_nearest_bedroom_counts(monkeypatch: pytest.MonkeyPatch) -> None:
    nav = clip_nav(True)
    planner = Planner(nav.episode.navmap)
    planner.plan_from(np.array([0.5, 0.5]))
    nav.state.start_distance = planner.distance.copy()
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
    assert nav.state.ordinals.chosen == {0: 1}


def ordinal_house(directory: Path) -> Path:
    """The test house with one episode whose keyphrase has an ordinal."""
    write_house(directory)
    with NavEnv(load_scene(directory), EnvConfig()) as env:
        [ep, _] = house_episodes(directory, env.navmap)
    ep = replace(ep, id="ordinal", instruction="Walk into the second bedroom and make the bed.")
    save_episodes(directory / "episodes.json", "house", [ep])
    return directory


def test_rank_ordinals_alone_renders_depth_and_records_the_episode_ok(tmp_path: Path) -> None:
    """Ordinals read 3-D points from depth: ``eval --rank-ordinals`` without --approach or
    --memory must render it, or the ordinal episode fails (it used to)."""
    scene = ordinal_house(tmp_path / "house")
    spec = NavigatorSpec(
        navigator="clip-nav",
        scorer="semantic",
        clipnav=ClipNavConfig(continuous=ContinuousConfig(rank_ordinals=True)),
    )
    assert spec.requirements.depth and not NavigatorSpec(navigator="clip-nav").requirements.depth
    out = tmp_path / "results"
    args = ["eval", "--scene", str(scene), "--navigator", "clip-nav", "--scorer", "semantic"]
    assert main([*args, "--rank-ordinals", "--out", str(out), "--no-progress"]) == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines if line.strip()]
    assert [r["episode_id"] for r in records] == ["ordinal"]
    assert records[0]["status"] == "ok", records[0].get("error")
    # the ordinal keyphrase was grounded and ranked (from depth) at least once
    assert any("instance_rank" in d for d in records[0]["decisions"])
