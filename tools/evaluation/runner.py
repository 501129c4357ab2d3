"""Run one episode: a navigator in a NavEnv, scored against the episode's goal."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from clipnav.navigator.base import NavContext, Navigator, NavigatorMaps
from clipnav.sim.env import NavEnv
from clipnav.sim.errors import ConfigError, NavMapError
from clipnav.sim.types import Stop
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.success import SuccessChecker
from clipnav.tools.results.metrics import episode_metrics
from clipnav.tools.results.records import EpisodeRecord
from clipnav.tools.results.taxonomy import stop_block


@dataclass(frozen=True)
class RunnerConfig:
    """max_decisions: safety cap on navigator calls (navigators have their own budgets)."""

    max_decisions: int = 60

    def __post_init__(self) -> None:
        if self.max_decisions < 1:
            raise ConfigError(f"max_decisions must be >= 1, got {self.max_decisions}")


@dataclass
class EpisodeResult:
    """What one episode produced; ``record()`` is the results-file line."""

    episode: Episode
    navigator: str
    seed: int
    trajectory: np.ndarray  # (K, 2) metres
    decisions: list[dict[str, Any]]
    metrics: dict[str, float]
    timings: dict[str, float]
    stop_reason: str
    stop: dict[str, Any]
    """Where it stopped relative to the target (:func:`tools.results.taxonomy.stop_block`)."""

    def record(self) -> EpisodeRecord:
        return EpisodeRecord.ok(
            self.episode,
            navigator=self.navigator,
            seed=self.seed,
            metrics=self.metrics,
            stop_reason=self.stop_reason,
            stop=self.stop,
            trajectory=self.trajectory,
            decisions=self.decisions,
            timings=self.timings,
        )


class StepObserver:
    """Hook for traces: called after reset and after every decision. Default: nothing.

    An observer with ``wants_maps`` gets the navigator's maps (:class:`NavigatorMaps`,
    for navigators that build them) as ``info["maps"]`` with every decision."""

    wants_maps: bool = False

    def on_reset(self, env: NavEnv, episode: Episode, obs: Any) -> None:
        return None

    def on_decision(
        self, env: NavEnv, decision: dict[str, Any], obs: Any, info: dict[str, Any]
    ) -> None:
        return None

    def on_end(self, env: NavEnv, result: EpisodeResult) -> None:
        return None

    def on_abort(self, env: NavEnv, error: BaseException) -> None:
        """The episode raised (or was interrupted); finish whatever was being written."""
        return None


ObserverFor = Callable[[Episode], StepObserver | None]
"""Makes an episode's observer (traces); must pickle to be used with workers."""


def navigator_maps(navigator: Navigator) -> NavigatorMaps | None:
    """The navigator's maps (value map, explored cells, frontiers) if it builds any."""
    maps = getattr(navigator, "maps", None)
    return maps() if callable(maps) else None


def run_episode(
    env: NavEnv,
    navigator: Navigator,
    episode: Episode,
    checker: SuccessChecker,
    *,
    seed: int = 0,
    config: RunnerConfig = RunnerConfig(),
    observer: StepObserver | None = None,
) -> EpisodeResult:
    """Reset at the episode's start, let the navigator act until STOP, compute metrics."""
    observer = observer or StepObserver()
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed, options={"pose": episode.start})
    navigator.reset(episode.instruction, NavContext(env.navmap, np.random.default_rng(seed)))
    observer.on_reset(env, episode, obs)
    try:
        result = _run(env, navigator, episode, checker, obs, observer, config, seed, t0)
    except BaseException as exc:
        observer.on_abort(env, exc)
        raise
    observer.on_end(env, result)
    return result


def _run(
    env: NavEnv,
    navigator: Navigator,
    episode: Episode,
    checker: SuccessChecker,
    obs: Any,
    observer: StepObserver,
    config: RunnerConfig,
    seed: int,
    t0: float,
) -> EpisodeResult:
    loop = _act_until_stop(env, navigator, obs, observer, config)
    trajectory = np.asarray(env.trajectory, dtype=np.float64).reshape(-1, 2)
    metrics, stop = score_episode(env, episode, checker, trajectory)
    timings = {
        "total_s": time.perf_counter() - t0,
        "navigator_s": loop.navigator_s,
        "env_s": loop.env_s,
        "decisions": float(len(loop.decisions)),
    }
    return EpisodeResult(
        episode=episode,
        navigator=navigator.name,
        seed=seed,
        trajectory=trajectory,
        decisions=loop.decisions,
        metrics=metrics,
        timings=timings,
        stop_reason=loop.stop_reason,
        stop=stop,
    )


@dataclass
class _Loop:
    """What the decision loop produced: records, why it ended, seconds spent in each."""

    decisions: list[dict[str, Any]]
    stop_reason: str = "max_decisions"
    navigator_s: float = 0.0
    env_s: float = 0.0


def _act_until_stop(
    env: NavEnv, navigator: Navigator, obs: Any, observer: StepObserver, config: RunnerConfig
) -> _Loop:
    """Let the navigator act until STOP, the environment ends or the decision cap."""
    loop = _Loop(decisions=[])
    for _ in range(config.max_decisions):
        ta = time.perf_counter()
        action, decision = navigator.act(obs)
        loop.navigator_s += time.perf_counter() - ta
        record = decision.to_json()
        maps = navigator_maps(navigator) if observer.wants_maps else None
        info: dict[str, Any] = {} if maps is None else {"maps": maps}
        if isinstance(action, Stop):
            loop.stop_reason = decision.stop_reason or "stop"
            loop.decisions.append(record)
            observer.on_decision(env, record, obs, info)
            break
        te = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(action)
        if maps is not None:
            info["maps"] = maps
        loop.env_s += time.perf_counter() - te
        record["control"] = str(info.get("status", ""))
        loop.decisions.append(record)
        observer.on_decision(env, record, obs, info)
        if truncated or terminated:
            loop.stop_reason = "env_truncated" if truncated else "env_terminated"
            break
    return loop


def score_episode(
    env: NavEnv, episode: Episode, checker: SuccessChecker, trajectory: np.ndarray
) -> tuple[dict[str, float], dict[str, Any]]:
    """The episode's metrics (:func:`episode_metrics`) and its ``stop`` block
    (:func:`stop_block`) for the (K, 2) ``trajectory``, metres, stop last."""
    stop_xy = trajectory[-1]
    goal = episode.goal
    success = checker.at(stop_xy, goal)
    oracle = success or checker.ever(trajectory, goal)
    try:
        ne = env.navmap.geodesic(env.navmap.nearest_free(stop_xy), np.asarray(goal.point))
    except NavMapError:
        ne = float(np.linalg.norm(stop_xy - np.asarray(goal.point)))
    metrics = episode_metrics(
        success=success,
        oracle_success=oracle,
        trajectory=trajectory,
        reference_path=episode.reference_array,
        shortest_length=episode.shortest_path_length,
        navigation_error=ne,
    )
    stop = stop_block(checker.distance(stop_xy, goal), checker.visible(stop_xy, goal), goal.radius)
    return {k: float(v) for k, v in metrics.items()}, stop
