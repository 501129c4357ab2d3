"""Two evaluations of the same episodes, decision by decision (e.g. fp32 against int8).

    .venv/bin/python benchmarks/paired_decisions.py RESULTS_A RESULTS_B [--out OUT.json]

Per episode both ran: the same success, the same outcome
(:func:`tools.results.taxonomy.outcome`), and the decisions while the two trajectories
coincide (the same pose, 1 mm): the same chosen view (``chosen_view``), the same argmax of
the four views' keyphrase and activity scores, the same action (action, waypoint, stop
reason). After the first decision that differs the robots stand elsewhere and nothing is
compared. Also SR per split with its 95 % Wilson interval and the exact McNemar p of the
successes only one run has.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

POSE_TOLERANCE = 1e-3
"""Metres (and radians): two decisions are at the same pose within this."""


def load(results: Path) -> dict[str, dict[str, Any]]:
    """episode id -> record of ``results/episodes.jsonl``."""
    lines = (results / "episodes.jsonl").read_text().splitlines()
    return {r["episode_id"]: r for r in map(json.loads, lines)}


def _argmax(values: Sequence[float] | None) -> int | None:
    return None if values is None else int(np.argmax(values))


def _action(d: Mapping[str, Any]) -> tuple[Any, ...]:
    return (d.get("action"), d.get("waypoint"), d.get("stop_reason"))


def compare_decisions(
    da: Sequence[Mapping[str, Any]], db: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """Counts over the coinciding decisions of one episode and where the runs part
    (``diverged_at``: the first decision index whose pose differs, None if none does)."""
    n = {"compared": 0, "chosen_view": 0, "kgs_argmax": 0, "ac_argmax": 0, "action": 0}
    diverged_at = None
    for i, (x, y) in enumerate(zip(da, db, strict=False)):
        if np.abs(np.subtract(x["pose"], y["pose"])).max() > POSE_TOLERANCE:
            diverged_at = i
            break
        n["compared"] += 1
        n["chosen_view"] += x.get("chosen_view") == y.get("chosen_view")
        n["kgs_argmax"] += _argmax(x.get("kgs")) == _argmax(y.get("kgs"))
        n["ac_argmax"] += _argmax(x.get("ac_scores")) == _argmax(y.get("ac_scores"))
        n["action"] += _action(x) == _action(y)
    if diverged_at is None and len(da) != len(db):
        diverged_at = min(len(da), len(db))
    return {**n, "diverged_at": diverged_at}


def compare(a: Mapping[str, dict[str, Any]], b: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    """The module doc's fields over the episodes both ``a`` and ``b`` hold."""
    from clipnav.tools.results.significance import mcnemar_p, wilson_interval
    from clipnav.tools.results.taxonomy import outcome

    ids = sorted(set(a) & set(b))
    totals = {"compared": 0, "chosen_view": 0, "kgs_argmax": 0, "ac_argmax": 0, "action": 0}
    split_counts: dict[str, list[int]] = {}
    same = {"success": 0, "outcome": 0, "all_decisions": 0}
    only_a = only_b = 0
    for e in ids:
        ra, rb = a[e], b[e]
        sa, sb = bool(ra["metrics"]["success"]), bool(rb["metrics"]["success"])
        same["success"] += sa == sb
        same["outcome"] += outcome(ra) == outcome(rb)
        only_a, only_b = only_a + (sa and not sb), only_b + (sb and not sa)
        c = compare_decisions(ra["decisions"], rb["decisions"])
        same["all_decisions"] += c["diverged_at"] is None
        for k in totals:
            totals[k] += c[k]
        s = split_counts.setdefault(ra["split"], [0, 0, 0])
        s[0], s[1], s[2] = s[0] + 1, s[1] + sa, s[2] + sb
    splits = {
        name: {
            "n": n,
            "sr_a": sa / n,
            "sr_a_ci95": wilson_interval(sa, n),
            "sr_b": sb / n,
            "sr_b_ci95": wilson_interval(sb, n),
        }
        for name, (n, sa, sb) in split_counts.items()
    }
    agreement = {
        k: round(v / max(totals["compared"], 1), 5) for k, v in totals.items() if k != "compared"
    }
    return {
        "episodes": len(ids),
        "same_episodes": same,
        "success_only_a": only_a,
        "success_only_b": only_b,
        "mcnemar_p": mcnemar_p(only_a, only_b),
        "decisions_compared": totals["compared"],
        "decision_agreement": agreement,
        "splits": splits,
    }


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("a", type=Path, help="results directory (the reference)")
    p.add_argument("b", type=Path, help="results directory of the same episodes")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = p.parse_args()
    result = {"a": str(args.a), "b": str(args.b), **compare(load(args.a), load(args.b))}
    text = json.dumps(result, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
