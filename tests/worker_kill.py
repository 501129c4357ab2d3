"""A test fixture that kills worker processes: the observer factory of an evaluation
that makes the process running chosen episodes ``os._exit`` at their first decision.

It pickles to worker processes and Ray actors like any observer factory. Attempts are
counted with marker files in ``directory`` (shared by the parent and every worker), so
"die on the first N attempts of episode E" holds across fresh workers.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.runner import StepObserver

EXIT_CODE = 86


class _ExitAtFirstDecision(StepObserver):
    def on_decision(self, env: Any, decision: Any, obs: Any, info: Any) -> None:
        os._exit(EXIT_CODE)


@dataclass(frozen=True)
class KillWorkers:
    """``deaths``: episode id -> how many of its first attempts die (exit code 86)."""

    directory: Path
    deaths: Mapping[str, int] = field(default_factory=dict)

    def attempts(self, episode_id: str) -> int:
        """Attempts of ``episode_id`` started so far."""
        return len(list(Path(self.directory).glob(f"{episode_id}.attempt*")))

    def __call__(self, episode: Episode) -> StepObserver | None:
        n = self.attempts(episode.id)
        Path(self.directory, f"{episode.id}.attempt{n + 1}").touch()
        if n < self.deaths.get(episode.id, 0):
            return _ExitAtFirstDecision()
        return None
