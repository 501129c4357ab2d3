"""What `clipnav run` and `clipnav demo` print about an episode."""

from __future__ import annotations

from clipnav.navigator.base import Navigator
from clipnav.tools.evaluation.runner import EpisodeResult
from clipnav.tools.results.decisions import decision_row


def navigator_line(navigator: Navigator) -> str:
    """``navigator NAME, scorer SCORER`` (no scorer for the random walk)."""
    scorer = navigator.config_dict().get("scorer")
    return f"navigator {navigator.name}" + (f", scorer {scorer}" if scorer else "")


def print_result(result: EpisodeResult) -> None:
    """The instruction, one row per decision, and the metrics."""
    print(f"episode {result.episode.id}: {result.episode.instruction}")
    for d in result.decisions:
        print(decision_row(d))
    print("  " + "  ".join(f"{k}={v:.2f}" for k, v in result.metrics.items()))
