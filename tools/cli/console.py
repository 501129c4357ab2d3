"""What `clipnav run` and `clipnav demo` print about an episode: which navigator and
scorer, the instruction's breakdown, one labelled row per decision, the metrics and the
outcome in words."""

from __future__ import annotations

from clipnav.navigator.base import Navigator
from clipnav.navigator.instructions import Breakdown, break_down
from clipnav.navigator.spec import NavigatorSpec
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.runner import EpisodeResult
from clipnav.tools.results.decisions import decision_header, decision_row, row_key
from clipnav.tools.results.taxonomy import describe

ORACLE_NOTE = " (reads the segmentation: an upper bound on grounding, not CLIP)"


def navigator_line(navigator: Navigator) -> str:
    """``navigator value-map, scorer semantic-oracle (...)``, for every navigator."""
    scorer = getattr(navigator, "scorer", None)
    if scorer is None:
        return f"navigator {navigator.name}, scorer none (the random walk scores no views)"
    note = ORACLE_NOTE if scorer.name == "semantic-oracle" else ""
    return f"navigator {navigator.name}, scorer {scorer.name}{note}"


def breakdown_of(navigator: Navigator, instruction: str, spec: NavigatorSpec) -> Breakdown | None:
    """The breakdown the navigator used (None for the random walk, which reads none)."""
    if getattr(navigator, "scorer", None) is None:
        return None
    used = getattr(navigator, "breakdown", None)
    if isinstance(used, Breakdown):
        return used
    c = spec.clipnav
    return break_down(instruction, method=c.breakdown, max_words=c.max_words)


def target_name(episode: Episode) -> str | None:
    """The goal object's category (else its id); None for a goal without an object."""
    goal = episode.goal
    if goal.object_id is None:
        return None
    return goal.category or goal.object_id


def print_result(result: EpisodeResult, breakdown: Breakdown | None) -> None:
    """The instruction and its breakdown, one row per decision under labelled columns, the
    metrics and the outcome (:func:`tools.results.taxonomy.describe`)."""
    print(f"episode {result.episode.id}: {result.episode.instruction}")
    if breakdown is not None:
        print(
            f"NC: {breakdown.nc!r}  AC: {breakdown.ac!r}  keyphrases: {list(breakdown.keyphrases)}"
        )
    print(row_key(result.decisions))
    print(decision_header())
    for d in result.decisions:
        print(decision_row(d))
    print("  " + "  ".join(f"{k}={v:.2f}" for k, v in result.metrics.items()))
    print("outcome: " + describe(result.record(), target_name(result.episode)))
