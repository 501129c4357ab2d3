"""Text of a decision record (one entry of a results record's ``decisions``): the row
`clipnav run` and `demo` print, and the line a trace logs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from clipnav.sim.robot import CAMERA_NAMES


def scores_text(scores: Sequence[float]) -> str:
    """``0.10 0.72 0.05 0.00``: one score per view, two decimals."""
    return " ".join(f"{v:.2f}" for v in scores)


def waypoint_text(waypoint: Sequence[float]) -> str:
    """``(1.20, 3.40)``, metres."""
    return f"({waypoint[0]:.2f}, {waypoint[1]:.2f})"


def row_key(decisions: Sequence[Mapping[str, Any]]) -> str:
    """The key printed above :func:`decision_row` rows (what their columns hold)."""
    parts = []
    if any(d.get("kgs") for d in decisions):
        parts.append(
            "front left back right: keyphrase grounding score (KGS, 0-1) of each view; "
            "view: the one chosen"
        )
    parts.append("waypoint: x, y in metres")
    if any("sgs" in d for d in decisions):
        parts.append("sgs: sequence grounding score")
    return "; ".join(parts)


def decision_header(views: Sequence[str] = CAMERA_NAMES) -> str:
    """The column labels above :func:`decision_row` rows (one label per view)."""
    labels = " ".join(f"{v[:5]:>5s}" for v in views)
    return f"{'#':>4} {'action':9s} {'keyphrase':28s} {labels} {'view':5s} -> waypoint"


def decision_row(d: Mapping[str, Any]) -> str:
    """``   3 waypoint  the kitchen    0.10  0.72  0.05  0.00 left  -> (1.20, 3.40) sgs=0.72``:
    one KGS column per view, in camera order (blank for navigators without scores)."""
    kgs = d.get("kgs")
    wp = d.get("waypoint")
    kp = d.get("keyphrase", "")
    extra = f" sgs={d['sgs']:.2f}" if "sgs" in d else ""
    reason = f" [{d['stop_reason']}]" if d.get("stop_reason") else ""
    view = d.get("chosen_view") or ""
    head = f"  {d['step']:2d} {d['action']:9s} {kp[:28]:28s}"
    scores = " ".join(f"{v:5.2f}" for v in kgs) if kgs else " " * (6 * len(CAMERA_NAMES) - 1)
    return f"{head} {scores} {view:5s} -> {waypoint_text(wp) if wp else ''}{extra}{reason}"


def describe_decision(d: Mapping[str, Any]) -> str:
    """``step 3 waypoint "the kitchen" view=left kgs=[0.1 ...] ac=0.2 -> (1.20, 3.40)``."""
    parts = [f"step {d.get('step')}", str(d.get("action"))]
    if d.get("keyphrase"):
        parts.append(f'"{d["keyphrase"]}"')
    if d.get("chosen_view"):
        parts.append(f"view={d['chosen_view']}")
    if d.get("kgs") is not None:
        parts.append(f"kgs=[{scores_text(d['kgs'])}]")
    for key, label in (("ac_score", "ac"), ("sgs", "sgs")):
        if d.get(key) is not None:
            parts.append(f"{label}={d[key]:.2f}")
    if d.get("waypoint") is not None:
        parts.append("-> " + waypoint_text(d["waypoint"]))
    if d.get("stop_reason"):
        parts.append(f"[{d['stop_reason']}]")
    return " ".join(parts)
