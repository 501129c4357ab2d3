"""What the policies that follow an instruction share (CLIP-Nav, Seq CLIP-Nav, value map).

An :class:`InstructionPolicy` owns the scaffolding of an episode: telling its scorer that
an episode begins, the breakdown of the instruction into keyphrases and the activity
(:mod:`navigator.instructions`), the keyphrase schedule (:attr:`~InstructionPolicy.phrase`
guides now; :meth:`~InstructionPolicy.advance` moves to the next keyphrase; after the last
one the activity guides: the activity phase), the activity's stop threshold, the decision
count and its budget. A subclass builds its own episode state in ``_start`` and decides in
``_decide`` (a short dispatch over its named modes), and says in ``_needs_depth`` whether
its config reads depth; :meth:`~InstructionPolicy.requirements` answers for the class,
before any navigator exists.

Objects built once per navmap (waypoint chooser, planner) live in a :class:`NavmapCache`,
which the random walk uses too.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from clipnav.navigator.base import Decision, NavContext, Requirements, decision
from clipnav.navigator.instructions import Breakdown, break_down
from clipnav.navigator.instructions.llm import LLMConfig
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers import ScorerName, scorer_needs_segmentation
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.sim.types import STOP, Action, Observation

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap

T = TypeVar("T")

NOT_RESET = "call reset() before act()"


class NavmapCache(Generic[T]):
    """One object built from a navmap (``build(navmap)``), kept while the navmap stays the
    same object (an environment keeps one NavMap per scene) and rebuilt for another."""

    def __init__(self, build: Callable[[NavMap], T]) -> None:
        self._build = build
        self._key: int | None = None
        self._value: T | None = None

    def get(self, navmap: NavMap) -> T:
        if self._value is None or self._key != id(navmap):
            self._value = self._build(navmap)
            self._key = id(navmap)
        return self._value


@dataclass
class InstructionEpisode:
    """What every instruction policy knows of its episode: the map, the breakdown and the
    keyphrase schedule."""

    navmap: NavMap
    breakdown: Breakdown
    keyphrases: list[str]
    """the NC's keyphrases, in order (the NC itself when it has none)"""
    activity: str
    """the phrase that stops the episode (the AC, else the stop landmark)"""
    ac_threshold: float
    """the activity's stop threshold (its object's, else the config's)"""
    k: int = 0
    """index of the keyphrase that guides now; ``len(keyphrases)``: the activity phase"""
    step: int = 0
    """decisions made so far"""

    @property
    def in_activity(self) -> bool:
        """Every keyphrase grounded: the activity guides the view choice."""
        return self.k >= len(self.keyphrases)

    @property
    def phrase(self) -> str:
        """The phrase that guides now: a keyphrase, then the activity."""
        return self.keyphrases[self.k] if not self.in_activity else self.activity


class InstructionPolicy(ABC):
    """The scaffolding of an instruction policy; see the module docstring.

    ``policy`` holds the thresholds, budget and breakdown method (and the options the
    subclass reads); ``llm`` the endpoint of the ``llm`` breakdown."""

    name: str

    def __init__(
        self, scorer: GroundingScorer, policy: ClipNavConfig, llm: LLMConfig | None = None
    ) -> None:
        self.scorer = scorer
        self.policy = policy
        self.llm = llm
        self._episode: InstructionEpisode | None = None

    # ---- what it needs

    @staticmethod
    @abstractmethod
    def _needs_depth(policy: ClipNavConfig) -> bool:
        """Whether a policy of this class with config ``policy`` reads depth."""

    @classmethod
    def requirements(
        cls, policy: ClipNavConfig, scorer: ScorerName, threads: int | None = None
    ) -> Requirements:
        """What a policy of this class needs with config ``policy`` and scorer ``scorer``
        (``threads``: its scorer's torch threads, None: 1)."""
        return Requirements(
            depth=cls._needs_depth(policy),
            segmentation=scorer_needs_segmentation(scorer),
            threads=threads or 1,
        )

    @property
    def needs_depth(self) -> bool:
        return self._needs_depth(self.policy)

    @property
    def needs_segmentation(self) -> bool:
        return self.scorer.needs_segmentation

    # ---- the episode and its keyphrase schedule

    @property
    def episode(self) -> InstructionEpisode:
        """This episode's breakdown and schedule; RuntimeError before :meth:`reset`."""
        if self._episode is None:
            raise RuntimeError(NOT_RESET)
        return self._episode

    @property
    def breakdown(self) -> Breakdown:
        return self.episode.breakdown

    @property
    def keyphrases(self) -> list[str]:
        return self.episode.keyphrases

    @property
    def activity(self) -> str:
        return self.episode.activity

    @property
    def ac_threshold(self) -> float:
        return self.episode.ac_threshold

    @property
    def phrase(self) -> str:
        """The phrase that guides the view choice now: a keyphrase, then the activity."""
        return self.episode.phrase

    def advance(self) -> int:
        """Move on to the next keyphrase (or, after the last, the activity); its index."""
        self.episode.k += 1
        return self.episode.k

    def reset(self, instruction: str, context: NavContext) -> None:
        """Begin an episode: the scorer forgets the last one, the instruction is broken
        down, and the subclass makes its own state (``_start``)."""
        self.scorer.begin_episode()
        bd = break_down(
            instruction, method=self.policy.breakdown, max_words=self.policy.max_words, llm=self.llm
        )
        activity = bd.stop_phrase
        self._episode = InstructionEpisode(
            navmap=context.navmap,
            breakdown=bd,
            keyphrases=list(bd.keyphrases) or [bd.nc],
            activity=activity,
            ac_threshold=self.policy.activity_threshold(activity),
        )
        self._start(context)

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        """One decision: STOP once the budget is spent, else the subclass's ``_decide``."""
        episode = self.episode
        step = episode.step
        episode.step += 1
        data = self._decision_data()
        if step >= self.policy.max_steps:
            return STOP, decision(step, "stop", obs.pose, stop_reason="budget", data=data)
        return self._decide(obs, step, data)

    # ---- what a subclass adds

    @abstractmethod
    def _start(self, context: NavContext) -> None:
        """Make this episode's own state (after the breakdown)."""

    @abstractmethod
    def _decision_data(self) -> dict[str, Any]:
        """The fields every decision record starts with."""

    @abstractmethod
    def _decide(self, obs: Observation, step: int, data: dict[str, Any]) -> tuple[Action, Decision]:
        """Decision ``step`` (within the budget) on ``obs``; ``data`` goes into its record."""
