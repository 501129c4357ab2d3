"""The policies: random walk, CLIP-Nav and Seq CLIP-Nav (Dorbala et al.), in continuous space.

CLIP-Nav, per decision: score the current keyphrase on the four views (the Keyphrase
Grounding Score, KGS); the best view is the "CLIP-chosen image"; drive to the rule's
waypoint in it (:mod:`navigator.waypoints`), falling back to the next-best view when a
view has none. A chosen KGS at or above ``kgs_threshold`` moves on to the next keyphrase;
after the last one is grounded the agent is in the activity phase: the Activity Component
(AC) guides the view choice and its best score at or above ``ac_threshold`` stops the
episode (``stop_after_last_keyphrase=False`` lets the AC stop it at any time); the step
budget stops it otherwise.

Seq CLIP-Nav adds backtracking: the Sequence Grounding Score (SGS) is the mean KGS of the
chosen images over the last ``sgs_window`` nodes of the current keyphrase. When the SGS
falls below ``sgs_threshold`` after having reached it (the trail was found, then lost),
the agent goes back ``backtrack_nodes`` nodes and excludes the abandoned branch from later
choices. (Backtracking while nothing has been grounded yet would only undo exploration.)

Hints (:class:`~navigator.instructions.NavHint`, the directions the breakdown takes out of
the keyphrases): with ``follow_hints``, on the first decision of a keyphrase CLIP-Nav tries
the view a turn or straight hint of that keyphrase names first (:func:`preferred_view`);
without an AC, the stop landmark of the last stop hint is the phrase that stops the episode
(:attr:`~navigator.instructions.Breakdown.stop_phrase`). Level hints are not used (the
scenes have one level). The random walk ignores hints: it is the baseline.

Scores come from a :class:`~navigator.scorers.base.GroundingScorer`, normalised to [0, 1]
the same way for every scorer, so thresholds mean the same for CLIP and the oracle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from navigator.base import Action, Decision, NavContext
from navigator.instructions import BREAKDOWN_METHODS, BreakdownMethod, NavHint, break_down
from navigator.llm import LLMConfig
from navigator.scorers.base import GroundingScorer
from navigator.waypoints import WaypointChooser, WaypointConfig
from sim.env import STOP, Observation, Waypoint
from sim.errors import ConfigError
from sim.robot import CAMERA_NAMES

BREAKDOWNS = BREAKDOWN_METHODS


@dataclass(frozen=True)
class RandomWalkConfig:
    """steps: waypoints before STOP (the paper used 8, REVERIE's longest path)."""

    steps: int = 8
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)

    def __post_init__(self) -> None:
        if self.steps < 0:
            raise ConfigError(f"steps must be >= 0, got {self.steps}")


class RandomWalk:
    """A random navigable waypoint per step for a fixed budget, then STOP; it reads neither
    the instruction nor its hints (the baseline)."""

    name = "random"
    needs_segmentation = False

    def __init__(self, config: RandomWalkConfig = RandomWalkConfig()) -> None:
        self.config = config
        self._chooser: WaypointChooser | None = None
        self._navmap_id: int | None = None

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name, **asdict(self.config)}

    def reset(self, instruction: str, context: NavContext) -> None:
        if self._chooser is None or self._navmap_id != id(context.navmap):
            self._chooser = WaypointChooser(context.navmap, self.config.waypoints)
            self._navmap_id = id(context.navmap)
        self._rng = context.rng
        self._step = 0

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        if self._chooser is None:
            raise RuntimeError("call reset() before act()")
        step = self._step
        self._step += 1
        if step >= self.config.steps:
            return STOP, _decision(step, "stop", obs.pose, stop_reason="budget")
        wp = self._chooser.random(obs.pose, self._rng)
        if wp is None:
            return STOP, _decision(step, "stop", obs.pose, stop_reason="no_waypoint")
        return Waypoint(*wp), _decision(step, "waypoint", obs.pose, waypoint=wp)


@dataclass(frozen=True)
class ClipNavConfig:
    """Every threshold, window and budget of CLIP-Nav and Seq CLIP-Nav.

    kgs_threshold / ac_threshold: normalised scores in [0, 1].
    max_steps: decisions before a forced STOP. breakdown: keyphrase method.
    max_words: keyphrase length limit (long phrases hurt CLIP).
    sequence: enable Seq CLIP-Nav backtracking with sgs_window (n), sgs_threshold,
    backtrack_nodes (k) and max_backtracks. follow_hints: try the view a turn or
    straight hint names first (see the module docstring).
    """

    kgs_threshold: float = 0.6
    ac_threshold: float = 0.6
    max_steps: int = 20
    """decision budget"""
    breakdown: BreakdownMethod = "steps"
    """keyphrase method (llm: CLIPNAV_LLM_BASE_URL, CLIPNAV_LLM_MODEL, CLIPNAV_LLM_API_KEY)"""
    max_words: int = 6
    """keyphrase word limit"""
    stop_after_last_keyphrase: bool = True
    sequence: bool = False
    sgs_window: int = 3
    """Seq: n nodes in the SGS"""
    sgs_threshold: float = 0.25
    backtrack_nodes: int = 2
    """Seq: k"""
    max_backtracks: int = 3
    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    follow_hints: bool = True
    """ignore the turn and straight hints (by default CLIP-Nav tries the view they name first)"""

    def __post_init__(self) -> None:
        for name in ("kgs_threshold", "ac_threshold", "sgs_threshold"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1] (scores are normalised), got {v}")
        if self.breakdown not in BREAKDOWNS:
            raise ConfigError(f"breakdown must be one of {BREAKDOWNS}, got {self.breakdown!r}")
        if self.max_steps < 1 or self.max_words < 1:
            raise ConfigError("max_steps and max_words must be >= 1")
        if self.sgs_window < 1 or self.backtrack_nodes < 1 or self.max_backtracks < 0:
            raise ConfigError("need sgs_window >= 1, backtrack_nodes >= 1, max_backtracks >= 0")


class ClipNav:
    """CLIP-Nav; with ``config.sequence`` it is Seq CLIP-Nav."""

    def __init__(
        self,
        scorer: GroundingScorer,
        config: ClipNavConfig = ClipNavConfig(),
        llm: LLMConfig | None = None,
    ) -> None:
        self.scorer = scorer
        self.config = config
        self.llm = llm
        self.name = "seq-clip-nav" if config.sequence else "clip-nav"
        self._chooser: WaypointChooser | None = None
        self._navmap_id: int | None = None

    @property
    def needs_segmentation(self) -> bool:
        return self.scorer.needs_segmentation

    def config_dict(self) -> dict[str, Any]:
        return {"navigator": self.name, "scorer": self.scorer.name, **asdict(self.config)}

    def reset(self, instruction: str, context: NavContext) -> None:
        if self._chooser is None or self._navmap_id != id(context.navmap):
            self._chooser = WaypointChooser(context.navmap, self.config.waypoints)
            self._navmap_id = id(context.navmap)
        begin_episode = getattr(self.scorer, "begin_episode", None)
        if callable(begin_episode):  # scorers with per-episode caches (CLIP's images)
            begin_episode()
        bd = break_down(
            instruction,
            method=self.config.breakdown,
            max_words=self.config.max_words,
            llm=self.llm,
        )
        self.breakdown = bd
        self.keyphrases: list[str] = list(bd.keyphrases) or [bd.nc]
        self.activity: str = bd.stop_phrase
        self.hinted = -1  # the last keyphrase whose hint view was tried
        self.k = 0  # == len(keyphrases): every keyphrase grounded, the activity phase
        self.step = 0
        self.nodes: list[tuple[tuple[float, float], float]] = []  # (position, chosen KGS)
        self.since_advance = 0  # nodes since the keyphrase last changed
        self.best_sgs = 0.0
        self.visited: list[tuple[float, float]] = []
        self.excluded: list[tuple[float, float]] = []
        self.backtracks = 0

    @property
    def phrase(self) -> str:
        """The phrase that guides the view choice now: a keyphrase, then the activity."""
        return self.keyphrases[self.k] if self.k < len(self.keyphrases) else self.activity

    def act(self, obs: Observation) -> tuple[Action, Decision]:
        if self._chooser is None:
            raise RuntimeError("call reset() before act()")
        cfg = self.config
        pose = obs.pose
        here = (pose.x, pose.y)
        step = self.step
        self.step += 1
        in_activity = self.k >= len(self.keyphrases)
        data: dict[str, Any] = {
            "keyphrase_index": self.k,
            "keyphrase": self.phrase,
            "activity": self.activity,
            "backtracks": self.backtracks,
        }
        if step >= cfg.max_steps:
            return STOP, _decision(step, "stop", pose, stop_reason="budget", data=data)
        scores = self.scorer.score(obs.views, [self.phrase, self.activity])  # [4 views, 2]
        kgs, ac = scores[:, 0], scores[:, 1]
        data.update(
            kgs=[float(v) for v in kgs],
            ac_scores=[float(v) for v in ac],
            ac_score=float(ac.max()),
        )
        if (in_activity or not cfg.stop_after_last_keyphrase) and ac.max() >= cfg.ac_threshold:
            data["chosen_view"] = CAMERA_NAMES[int(np.argmax(ac))]
            return STOP, _decision(step, "stop", pose, stop_reason="activity_grounded", data=data)
        self.visited.append(here)
        prefer = None
        if cfg.follow_hints and self.hinted != self.k:
            prefer = preferred_view(self.breakdown.hints, self.k)
            self.hinted = self.k
            if prefer is not None:
                data["hint_view"] = CAMERA_NAMES[prefer]
        chosen, wp = self._choose(pose, kgs, prefer)
        if wp is None:
            return STOP, _decision(step, "stop", pose, stop_reason="no_waypoint", data=data)
        chosen_kgs = float(kgs[chosen])
        data["chosen_view"] = CAMERA_NAMES[chosen]
        self.nodes.append((here, chosen_kgs))
        self.since_advance += 1
        if cfg.sequence:
            back = self._sequence_check(data)
            if back is not None:
                self.excluded.append(wp)
                return Waypoint(*back), _decision(step, "backtrack", pose, waypoint=back, data=data)
        if not in_activity and chosen_kgs >= cfg.kgs_threshold:
            self.k += 1
            self.since_advance = 0
            self.best_sgs = 0.0
            data["advanced_to"] = self.k
        return Waypoint(*wp), _decision(step, "waypoint", pose, waypoint=wp, data=data)

    def _choose(
        self, pose: Any, kgs: np.ndarray, prefer: int | None = None
    ) -> tuple[int, tuple[float, float] | None]:
        """Best-scoring view that has a waypoint (the ``prefer`` view first), avoiding
        visited and excluded nodes; when no view has one, allow visited nodes, then
        anything (never a dead stop while the map has a way out)."""
        assert self._chooser is not None
        order = [int(v) for v in np.argsort(-kgs, kind="stable")]
        if prefer is not None:
            order = [prefer] + [v for v in order if v != prefer]
        for avoid in (self.visited + self.excluded, self.excluded, []):
            for view in order:
                wp = self._chooser.best(pose, view, avoid=avoid)
                if wp is not None:
                    return view, wp
        return -1, None

    def _sequence_check(self, data: dict[str, Any]) -> tuple[float, float] | None:
        """Seq CLIP-Nav: SGS over the last n nodes of the current keyphrase. Backtrack k
        nodes when it falls below the threshold after having reached it (the trail was
        found and then lost), excluding the abandoned branch; else None."""
        cfg = self.config
        n = min(cfg.sgs_window, self.since_advance)
        sgs = float(np.mean([s for _, s in self.nodes[-n:]]))
        data["sgs"] = sgs
        if n < cfg.sgs_window:
            return None
        if sgs >= cfg.sgs_threshold:
            self.best_sgs = max(self.best_sgs, sgs)
            return None
        if (
            self.best_sgs < cfg.sgs_threshold
            or len(self.nodes) <= cfg.backtrack_nodes
            or self.backtracks >= cfg.max_backtracks
        ):
            return None
        back_to = self.nodes[-1 - cfg.backtrack_nodes][0]
        self.excluded.extend(p for p, _ in self.nodes[-cfg.backtrack_nodes :])
        del self.nodes[-(cfg.backtrack_nodes + 1) :]  # back_to is added again on arrival
        self.since_advance = max(0, self.since_advance - cfg.backtrack_nodes - 1)
        self.backtracks += 1
        self.best_sgs = 0.0
        data["backtracks"] = self.backtracks
        return back_to


_HINT_VIEWS = {"left": "left", "right": "right", "around": "back", "ahead": "front"}


def preferred_view(hints: tuple[NavHint, ...], keyphrase_index: int) -> int | None:
    """The camera (index into ``CAMERA_NAMES``) that the hints of keyphrase
    ``keyphrase_index`` name: its first turn ("left", "right", "around" -> "back"), else a
    straight hint ("front"); None without either."""
    mine = [h for h in hints if h.keyphrase_index == keyphrase_index]
    turns = [h for h in mine if h.kind == "turn"] or [h for h in mine if h.kind == "straight"]
    return CAMERA_NAMES.index(_HINT_VIEWS[turns[0].value]) if turns else None


def _decision(
    step: int,
    action: str,
    pose: Any,
    waypoint: tuple[float, float] | None = None,
    stop_reason: str | None = None,
    data: dict[str, Any] | None = None,
) -> Decision:
    return Decision(
        step=step,
        action=action,
        pose=(float(pose.x), float(pose.y), float(pose.yaw)),
        waypoint=waypoint,
        stop_reason=stop_reason,
        data=dict(data or {}),
    )
