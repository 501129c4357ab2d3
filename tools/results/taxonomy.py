"""Why episodes fail: one outcome per results record, counted per split.

Outcomes, the first that applies:

1. ``error``: the episode raised (status ``"failed"``);
2. ``success``: the stop pose succeeded;
3. ``near_short``: stopped near but short, within twice the success radius of the
   target's footprint with the target visible;
4. ``passed_goal``: passed the goal without a stop decision there: the trajectory met
   the success condition (oracle success), but the episode ended elsewhere, whatever
   ended it (the budget, a stop decision elsewhere, no waypoint);
5. ``no_waypoint``: the navigator found nowhere to go (stop reason ``no_waypoint``);
6. ``wrong_place``: stopped, wrong place: the navigator stopped on its own elsewhere
   (another instance or room) and never met the success condition;
7. ``never_reached``: never near: the budget ran out without ever meeting it.

A record carries what this needs in its ``stop`` block: ``distance_to_target`` (metres
from the stop position to the target's footprint), ``target_visible`` and
``success_radius`` (metres), written by the episode runner.

:func:`outcome_gap` is the per-outcome difference between two runs' tables (e.g. a
learned scorer against the oracle on the same episodes), in percentage points.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.tools.results.records import EpisodeRecord, as_record

RecordLike = EpisodeRecord | Mapping[str, Any]
"""A record, or its JSON object (checked when read: :meth:`EpisodeRecord.from_json`)."""

OUTCOMES: tuple[str, ...] = (
    "success",
    "near_short",
    "wrong_place",
    "passed_goal",
    "never_reached",
    "no_waypoint",
    "error",
)
LABELS: dict[str, str] = {
    "success": "Success",
    "near_short": "Near, short",
    "wrong_place": "Stopped, wrong place",
    "passed_goal": "Passed goal, no stop",
    "never_reached": "Never near",
    "no_waypoint": "No waypoint",
    "error": "Error",
}
BUDGET_REASONS: frozenset[str] = frozenset({"budget", "max_decisions", "env_truncated"})
"""Stop reasons that mean the step budget (not the navigator) ended the episode."""
BUDGET_WORDS: dict[str, str] = {
    "budget": "the navigator's decision budget",
    "max_decisions": "the runner's decision cap",
    "env_truncated": "the environment's step limit",
}
STOP_KEYS: tuple[str, ...] = ("distance_to_target", "target_visible", "success_radius")


class TaxonomyError(ClipNavError):
    """A record lacks what the failure taxonomy needs."""


def stop_block(distance: float, visible: bool, radius: float) -> dict[str, Any]:
    """The record's ``stop`` block (see the module docstring)."""
    return {
        "distance_to_target": float(distance),
        "target_visible": bool(visible),
        "success_radius": float(radius),
    }


def has_stop_block(record: RecordLike) -> bool:
    """True for failed records and for ok records with a complete ``stop`` block."""
    r = as_record(record)
    if r.status != "ok":
        return True
    return r.stop is not None and all(k in r.stop for k in STOP_KEYS)


def outcome(record: RecordLike) -> str:
    """The record's outcome, one of :data:`OUTCOMES` (see the module docstring)."""
    r = as_record(record)
    if r.status == "failed":
        return "error"
    if not has_stop_block(r) or r.stop is None or r.metrics is None:
        missing = [k for k in STOP_KEYS if k not in (r.stop or {})]
        raise TaxonomyError(
            f"record {r.episode_id!r} has no stop.{missing} (results written "
            "before the failure taxonomy existed; re-run the evaluation)"
        )
    metrics, stop = r.metrics, r.stop
    if metrics["success"]:
        return "success"
    if stop["target_visible"] and stop["distance_to_target"] <= 2.0 * stop["success_radius"]:
        return "near_short"
    if metrics["oracle_success"]:
        return "passed_goal"
    reason = str(r.stop_reason)
    if reason == "no_waypoint":
        return "no_waypoint"
    return "never_reached" if reason in BUDGET_REASONS else "wrong_place"


def describe(record: RecordLike, target: str | None = None) -> str:
    """The record's outcome in words, with where it stopped: ``"near, short: stopped 0.75 m
    from the goal point, outside the sofa's success region (1.62 m from its footprint;
    success: within 1.5 m, in view)"``. NE is the geodesic distance to the goal point;
    success is judged against the target object's footprint. ``target``: the object's name
    (None: a goal without an object, judged against the goal point)."""
    r = as_record(record)
    kind = outcome(r)
    if kind == "error":
        return f"error: the episode raised: {r.error}"
    assert r.metrics is not None and r.stop is not None  # outcome() checked both
    ne, stop = float(r.metrics["ne"]), r.stop
    d, radius = float(stop["distance_to_target"]), float(stop["success_radius"])
    where = f"stopped {ne:.2f} m from the goal point"
    if target is None:
        region = f"{d:.2f} m from the goal point, success within {radius:.1f} m"
        inside = f"within the goal point's {radius:.1f} m success radius"
        outside = f"outside the goal point's {radius:.1f} m success radius"
    else:
        seen = "in view" if stop["target_visible"] else "not in view"
        region = f"{d:.2f} m from its footprint, {seen}; success: within {radius:.1f} m, in view"
        inside = f"within the {target}'s success region ({d:.2f} m from it, in view)"
        outside = f"outside the {target}'s success region ({region})"
    reason = str(r.stop_reason)
    if reason in BUDGET_WORDS:
        ended = f"{BUDGET_WORDS[reason]} ran out"
    elif reason == "no_waypoint":
        ended = "the navigator found nowhere to go"
    else:
        ended = f"the navigator stopped ({reason})"
    return {
        "success": f"success: {where}, {inside}",
        "near_short": f"near, short: {where}, {outside}",
        "passed_goal": f"passed goal, no stop: met the success condition on the way, but "
        f"{ended} elsewhere; {where}, {outside}",
        "wrong_place": f"stopped, wrong place: {ended} {ne:.2f} m from the goal point, "
        f"never having met the success condition; {outside}",
        "never_reached": f"never near: {ended} without meeting the success condition; "
        f"{where}, {outside}",
        "no_waypoint": f"no waypoint: {ended}; {where}, {outside}",
    }[kind]


@dataclass(frozen=True)
class Taxonomy:
    """Outcome counts of one split, and the stop-to-target distance (metres) over its ok
    episodes (None when there are none)."""

    count: int
    counts: dict[str, int]
    stop_distance_mean: float | None
    stop_distance_median: float | None

    def fraction(self, name: str) -> float | None:
        return None if self.count == 0 else self.counts[name] / self.count

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def taxonomy(records: Sequence[RecordLike]) -> Taxonomy:
    """Outcome counts over ``records`` (every episode, failed ones included)."""
    typed = [as_record(r) for r in records]
    counts = dict.fromkeys(OUTCOMES, 0)
    for r in typed:
        counts[outcome(r)] += 1
    dist = [float(r.stop["distance_to_target"]) for r in typed if r.status == "ok" and r.stop]
    return Taxonomy(
        count=len(records),
        counts=counts,
        stop_distance_mean=float(np.mean(dist)) if dist else None,
        stop_distance_median=float(np.median(dist)) if dist else None,
    )


def taxonomy_by_split(records: Sequence[RecordLike]) -> dict[str, Taxonomy] | None:
    """:func:`taxonomy` per split and ``"all"``; None when any ok record predates the
    ``stop`` block (old results: nothing to classify)."""
    typed = [as_record(r) for r in records]
    if not all(has_stop_block(r) for r in typed):
        return None
    by_split: dict[str, list[RecordLike]] = {}
    for r in typed:
        by_split.setdefault(r.split, []).append(r)
    out = {name: taxonomy(rs) for name, rs in sorted(by_split.items())}
    out["all"] = taxonomy(typed)
    return out


def rows(table: Mapping[str, Taxonomy]) -> list[list[str]]:
    """Header + one row per split: outcome shares in percent, stop distances in metres."""
    header = ["Split", "N", *(LABELS[o] + " %" for o in OUTCOMES), "Stop dist mean (m)"]
    header.append("Stop dist median (m)")
    out = [header]
    for name, t in table.items():
        shares = [_pct(t.fraction(o)) for o in OUTCOMES]
        out.append(
            [name, str(t.count), *shares, _m(t.stop_distance_mean), _m(t.stop_distance_median)]
        )
    return out


def outcome_gap(first: Taxonomy, other: Taxonomy) -> dict[str, float | None]:
    """Per outcome, ``other``'s share minus ``first``'s, in percentage points of each
    run's episodes (None where either has no episode)."""
    out: dict[str, float | None] = {}
    for name in OUTCOMES:
        a, b = first.fraction(name), other.fraction(name)
        out[name] = None if a is None or b is None else 100.0 * (b - a)
    return out


def gap_rows(first: Mapping[str, Taxonomy], other: Mapping[str, Taxonomy]) -> list[list[str]]:
    """Header + one row per outcome: :func:`outcome_gap` per split both tables have, in
    signed percentage points."""
    splits = [name for name in other if name in first]
    gaps = {name: outcome_gap(first[name], other[name]) for name in splits}
    out = [["Outcome", *splits]]
    for o in OUTCOMES:
        cells = [gaps[name][o] for name in splits]
        out.append([LABELS[o], *("-" if v is None else f"{v:+.1f}" for v in cells)])
    return out


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100.0 * v:.1f}"


def _m(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"
