"""int8 against fp32 on a trained grounder: chosen-view agreement, grounding AUC, score time.

    .venv/bin/python benchmarks/bench_int8_grounder.py --model RUN --data DATA --out OUT.json

``RUN`` is a grounder run (``clipnav grounding-train``, calibrated), ``DATA`` grounding views
(``clipnav grounding-data --benchmark ...``). Per split of the data:

- **chosen-view agreement**: for every pose (its four camera views) and every phrase (the
  grounding evaluation's phrases plus "<nav verb> the <room>" keyphrases), the view with
  the highest score under int8 against the one under fp32; also restricted to the pairs
  whose fp32 best score reaches 0.5, the run's ``candidate_threshold`` and its
  ``ac_threshold`` (the choices that act in navigation);
- the share of (view, phrase) scores on the same side of ``candidate_threshold``;
- the largest and mean absolute score difference, and the fp32 top-2 margin of the pairs
  int8 flips;
- room / object / activity AUC and four-view top-1 at both precisions
  (:func:`tools.grounding.evaluate.grounding_metrics`).

Then the time of one decision's scoring (four random 224 px views, two keyphrases) at one
torch thread, fp32 and int8 timed in alternating pairs: medians of wall and CPU time and
the median of the paired wall-time ratios. Noisy machines: compare the pairs, not runs.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

THREADS = 1
TIMED_DECISIONS = 200


def pose_groups(records: list[Any], indices: np.ndarray) -> np.ndarray:
    """(P, 4) row numbers into ``indices``: the four camera views of each pose."""
    groups: dict[tuple[str, tuple[float, ...]], list[int]] = {}
    for row, i in enumerate(indices):
        r = records[int(i)]
        groups.setdefault((r.scene, tuple(r.pose)), []).append(row)
    return np.array([g for g in groups.values() if len(g) == 4], dtype=np.int64).reshape(-1, 4)


def agreement_row(
    fp32: np.ndarray, int8: np.ndarray, groups: np.ndarray, thresholds: dict[str, float]
) -> dict[str, Any]:
    """fp32 / int8 scores (n, T) of one split -> the agreement fields of the module doc."""
    from clipnav.tools.perf.precision import chosen_views, top2_margins

    per = {"fp32": fp32[groups], "int8": int8[groups]}  # (P, 4, T)
    agree = chosen_views(per["fp32"]) == chosen_views(per["int8"])  # (P, T)
    margin = top2_margins(per["fp32"])
    best = per["fp32"].max(axis=1)
    gated = {}
    for name, t in thresholds.items():
        m = best >= t
        gated[name] = {
            "threshold": t,
            "pairs": int(m.sum()),
            "agreement": round(float(agree[m].mean()), 5) if m.any() else None,
            "flipped": int((~agree[m]).sum()),
        }
    cand = thresholds["candidate"]
    return {
        "poses": int(len(groups)),
        "pairs": int(agree.size),
        "agreement": round(float(agree.mean()), 5),
        "flipped": int((~agree).sum()),
        "flipped_fp32_margin_max": float(margin[~agree].max()) if (~agree).any() else 0.0,
        "fp32_margin_median": float(np.median(margin)),
        "agreement_where_fp32_best_passes": gated,
        "same_side_of_candidate_threshold": round(
            float(np.mean((fp32 >= cand) == (int8 >= cand))), 6
        ),
        "max_score_diff": float(np.abs(int8 - fp32).max()),
        "mean_abs_score_diff": float(np.abs(int8 - fp32).mean()),
    }


class _Views:
    """The part of ``sim.types.Views`` a CLIP scorer reads."""

    def __init__(self, rgb: np.ndarray) -> None:
        self.rgb = rgb  # (4, H, W, 3) uint8
        self.segmentation = None


def score_times(scorers: dict[str, Any], n: int = TIMED_DECISIONS) -> dict[str, Any]:
    """Median wall / CPU ms of one decision's scoring per precision, alternating order."""
    rng = np.random.default_rng(0)
    wall: dict[str, list[float]] = {p: [] for p in scorers}
    cpu: dict[str, list[float]] = {p: [] for p in scorers}
    names = list(scorers)
    for i in range(n + 1):
        views = _Views(rng.integers(0, 256, (4, 224, 224, 3), dtype=np.uint8))
        for p in names if i % 2 else names[::-1]:
            scorers[p].begin_episode()
            c, t = time.process_time(), time.perf_counter()
            scorers[p].score(views, ["the kitchen", "clean the sink"])
            if i:  # the first decision warms up
                wall[p].append(time.perf_counter() - t)
                cpu[p].append(time.process_time() - c)
    ratio = np.median(np.array(wall["int8"]) / np.array(wall["fp32"]))
    return {
        "threads": THREADS,
        "decisions": n,
        "wall_ms": {p: round(1000 * float(np.median(v)), 2) for p, v in wall.items()},
        "cpu_ms": {p: round(1000 * float(np.median(v)), 2) for p, v in cpu.items()},
        "int8_over_fp32_wall_paired_median": round(float(ratio), 3),
    }


def measure(run: Path, data_dir: Path) -> dict[str, Any]:
    """Every field of the module doc, per split of ``data_dir``."""
    from clipnav.navigator.scorers.clip import ClipConfig
    from clipnav.navigator.scorers.learned import load_run_scorer
    from clipnav.tools.episodes.apartment import NAV_VERBS
    from clipnav.tools.grounding.evaluate import clip_score_fn, grounding_metrics, phrases_for
    from clipnav.tools.grounding.shards import load_data
    from clipnav.tools.perf.precision import precision_scorers

    torch.set_num_threads(THREADS)
    fp32 = load_run_scorer(ClipConfig(pretrained=str(run), image_cache_size=0, precision="fp32"))
    scorers = precision_scorers(fp32, ("fp32", "int8"))
    stored = json.loads((run / "thresholds.json").read_text())
    thresholds = {
        "0.5": 0.5,
        "candidate": float(stored["candidate_threshold"]),
        "ac": float(stored["ac_threshold"]),
    }
    data = load_data(data_dir)
    phrases = phrases_for(data)
    rooms = sorted({p.query.name for p in phrases if p.type == "room"})
    verbs = list(dict.fromkeys(v.lower() for v in NAV_VERBS))[:3]
    texts = [p.text for p in phrases] + [f"{v} the {r}" for v in verbs for r in rooms]
    out: dict[str, Any] = {"run": str(run), "data": str(data_dir), "phrases": len(texts)}
    out["thresholds"], out["splits"] = thresholds, {}
    for split in sorted({e.split for e in data.scenes.values()}):
        idx = data.split_indices(split)
        scores = {p: clip_score_fn(s, data)(idx, texts) for p, s in scorers.items()}
        row = agreement_row(
            scores["fp32"], scores["int8"], pose_groups(data.records, idx), thresholds
        )
        row["auc_top1"] = {
            p: {
                k: (v["auc"], v["top1"])
                for k, v in grounding_metrics(clip_score_fn(s, data), data, idx, phrases).items()
            }
            for p, s in scorers.items()
        }
        out["splits"][split] = row
        print(split, json.dumps(row), flush=True)
    out["score_time"] = score_times(scorers)
    print(json.dumps(out["score_time"]), flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--model", required=True, type=Path, help="grounder run directory")
    p.add_argument("--data", required=True, type=Path, help="grounding data directory")
    p.add_argument("--out", required=True, type=Path, help="JSON file to write")
    a = p.parse_args()
    result = measure(a.model, a.data)
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
