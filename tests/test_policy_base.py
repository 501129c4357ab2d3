"""The instruction policies' shared scaffolding (navigator/policies/base.py): the navmap
cache, the keyphrase schedule, the scorer's episode start, and what each policy needs."""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import pytest
from clipnav.navigator.base import NavContext, Requirements
from clipnav.navigator.policies.base import NOT_RESET, NavmapCache
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig, ContinuousConfig
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.scorers import SCORERS, scorer_needs_segmentation
from clipnav.navigator.scorers.base import GroundingScorer, ScorerError
from clipnav.navigator.scorers.semantic import SemanticScorer
from clipnav.sim.types import Views

from tests.grids import corridor

INSTRUCTION = "Walk into the bedroom, go to the bed and make the bed."


class CountingScorer(GroundingScorer):
    """A test double: scores nothing, counts the episodes it is told about."""

    name = "counting-test-double"
    is_oracle = False
    needs_segmentation = False

    def __init__(self) -> None:
        self.episodes = 0

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        return np.zeros((4, len(phrases)))

    def begin_episode(self) -> None:
        self.episodes += 1


class PlainScorer(GroundingScorer):
    """A scorer that keeps nothing per episode: the protocol's begin_episode applies."""

    name = "plain-test-double"
    is_oracle = False
    needs_segmentation = False

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        return np.zeros((4, len(phrases)))


def test_the_navmap_cache_builds_once_per_navmap_object() -> None:
    built: list[int] = []
    cache = NavmapCache(lambda navmap: built.append(id(navmap)) or len(built))
    a, b = corridor(), corridor()
    assert [cache.get(a), cache.get(a), cache.get(b), cache.get(b), cache.get(a)] == [1, 1, 2, 2, 3]
    assert built == [id(a), id(b), id(a)]


@pytest.mark.parametrize("policy", [ClipNav, ValueMapNavigator])
def test_reset_begins_the_scorers_episode_and_the_keyphrase_schedule(policy: type) -> None:
    scorer = CountingScorer()
    nav = policy(scorer, ClipNavConfig(ac_thresholds=(("bed", 0.9),)))
    with pytest.raises(RuntimeError, match=re.escape(NOT_RESET)):
        _ = nav.phrase
    for episode in (1, 2):
        nav.reset(INSTRUCTION, NavContext(corridor(), np.random.default_rng(0)))
        assert scorer.episodes == episode
        assert nav.keyphrases == ["walk into the bedroom", "go to the bed"]
        assert (nav.activity, nav.ac_threshold) == ("make the bed", 0.9)
        assert nav.phrase == "walk into the bedroom" and not nav.episode.in_activity
        assert nav.advance() == 1 and nav.phrase == "go to the bed"
        assert nav.advance() == 2 and nav.phrase == "make the bed" and nav.episode.in_activity


def test_a_scorer_without_episode_caches_gets_the_protocols_no_op() -> None:
    nav = ClipNav(PlainScorer())
    nav.reset(INSTRUCTION, NavContext(corridor(), np.random.default_rng(0)))
    assert PlainScorer().begin_episode() is None and nav.phrase == "walk into the bedroom"


@pytest.mark.parametrize(
    ("options", "depth"),
    [
        (ContinuousConfig(), False),
        (ContinuousConfig(approach=True), True),
        (ContinuousConfig(memory=True), True),
        (ContinuousConfig(rank_ordinals=True), True),  # ordinals rank 3-D points
        (ContinuousConfig(confirm_landmark=True, backtrack_to_anchor=True), False),
    ],
)
def test_clip_nav_says_what_it_needs_from_its_config(
    options: ContinuousConfig, depth: bool
) -> None:
    config = ClipNavConfig(continuous=options)
    assert ClipNav.requirements(config, "semantic") == Requirements(depth, True, 1)
    assert ClipNav.requirements(config, "clip", threads=3) == Requirements(depth, False, 3)
    assert ClipNav(SemanticScorer({}, 1), config).needs_depth == depth


def test_the_value_map_always_reads_depth_and_the_random_walk_never() -> None:
    assert ValueMapNavigator.requirements(ClipNavConfig(), "clip") == Requirements(True, False, 1)
    assert RandomWalk.requirements(RandomWalkConfig(), 2) == Requirements(False, False, 2)
    assert ValueMapNavigator(SemanticScorer({}, 1)).needs_depth
    assert not RandomWalk().needs_depth and not RandomWalk().needs_segmentation


def test_scorer_needs_segmentation_agrees_with_the_scorer_classes() -> None:
    from clipnav.navigator.scorers.clip import ClipScorer

    classes = {"clip": ClipScorer, "semantic": SemanticScorer}
    assert set(classes) == set(SCORERS)
    for name, cls in classes.items():
        assert scorer_needs_segmentation(name) is cls.needs_segmentation  # type: ignore[arg-type]
    with pytest.raises(
        ScorerError, match=r"unknown scorer 'blip'; choose from \('clip', 'semantic'\)"
    ):
        scorer_needs_segmentation("blip")  # type: ignore[arg-type]
