"""Grounding evaluation: per phrase type, ROC AUC of the score for views that show vs do
not show the thing, and four-view top-1 ("which of the four views shows it" where exactly
one does), for the learned grounder, the same architecture untrained (chance) and the
semantic oracle (the ceiling), on each split of the data (e.g. seen / unseen).

Phrases: "the <room type>", "the <category>", "the <colour> <category>" and the activity
"<verb> the <colour> <category>" (the episodes' first verb for that category), for every
room type, category and colour the data shows. Ground truth: :func:`labels.shows` (the
colour object for colour and activity phrases). AUC is the mean over phrases with at least
``MIN_CASES`` positives and negatives; top-1 pools every (pose, phrase) case of a type.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from clipnav.navigator.scorers.capability import PrecisionChoice
from clipnav.navigator.scorers.precision import Precision
from clipnav.navigator.scorers.semantic import GeomLabel, SemanticScorer
from clipnav.tools.episodes.apartment import ACTIVITIES
from clipnav.tools.grounding.labels import Query, shows
from clipnav.tools.grounding.metrics import four_view_top1, roc_auc
from clipnav.tools.grounding.shards import GroundingData, load_data

if TYPE_CHECKING:
    from clipnav.navigator.scorers.clip import ClipScorer

PHRASE_TYPES: tuple[str, ...] = ("room", "object", "object+colour", "activity")
MIN_CASES = 5
ScoreFn = Callable[[np.ndarray, list[str]], np.ndarray]
"""(data view indices (n,), phrases) -> (n, n_phrases) scores."""


@dataclass(frozen=True)
class Phrase:
    text: str
    type: str
    query: Query


def phrases_for(data: GroundingData) -> list[Phrase]:
    """Every phrase of the four types the data's things support, in a fixed order."""
    rooms: set[str] = set()
    cats: set[str] = set()
    coloured: set[tuple[str, str]] = set()
    for entry in data.scenes.values():
        for t in entry.things.values():
            if t.kind == "room":
                rooms.add(t.name)
            else:
                cats.add(t.name)
                coloured.update((t.name, c) for c in t.colors)
    out = [Phrase(f"the {r}", "room", Query("room", r)) for r in sorted(rooms)]
    out += [Phrase(f"the {c}", "object", Query("object", c)) for c in sorted(cats)]
    out += [
        Phrase(f"the {col} {c}", "object+colour", Query("object", c, col))
        for c, col in sorted(coloured)
    ]
    out += [
        Phrase(ACTIVITIES[c][0].format(o=f"the {col} {c}"), "activity", Query("object", c, col))
        for c, col in sorted(coloured)
        if c in ACTIVITIES
    ]
    return out


def truth_matrix(data: GroundingData, indices: np.ndarray, phrases: Sequence[Phrase]) -> np.ndarray:
    """(n, n_phrases) int8: 1 shows, 0 does not, -1 neither."""
    out = np.empty((len(indices), len(phrases)), dtype=np.int8)
    for row, i in enumerate(indices):
        rec, things = data.records[int(i)], data.things(int(i))
        for col, p in enumerate(phrases):
            v = shows(rec, things, p.query)
            out[row, col] = -1 if v is None else int(v)
    return out


def _pose_groups(data: GroundingData, indices: np.ndarray) -> np.ndarray:
    """(P, 4) row numbers into ``indices``: the four cameras of each pose."""
    groups: dict[tuple[str, tuple[float, float, float]], list[int]] = {}
    for row, i in enumerate(indices):
        r = data.records[int(i)]
        groups.setdefault((r.scene, r.pose), []).append(row)
    return np.array([g for g in groups.values() if len(g) == 4], dtype=np.int64).reshape(-1, 4)


def grounding_metrics(
    score_fn: ScoreFn, data: GroundingData, indices: np.ndarray, phrases: Sequence[Phrase]
) -> dict[str, dict[str, Any]]:
    """Per phrase type: auc (mean over phrases), phrases (how many entered it), top1, cases,
    per_phrase (text -> AUC of each phrase that entered the mean); auc / top1 None where no
    phrase / pose qualified."""
    truth = truth_matrix(data, indices, phrases)
    scores = score_fn(indices, [p.text for p in phrases])
    groups = _pose_groups(data, indices)
    out: dict[str, dict[str, Any]] = {}
    for kind in PHRASE_TYPES:
        cols = [k for k, p in enumerate(phrases) if p.type == kind]
        per_phrase: dict[str, float] = {}
        hits, cases = 0.0, 0
        for k in cols:
            t = truth[:, k]
            use = t >= 0
            if (t == 1).sum() >= MIN_CASES and (t == 0).sum() >= MIN_CASES:
                per_phrase[phrases[k].text] = roc_auc(scores[use, k], t[use] == 1)
            if len(groups):
                acc, n = four_view_top1(scores[groups, k], truth[groups, k])
                if n:
                    hits += acc * n
                    cases += n
        aucs = list(per_phrase.values())
        out[kind] = {
            "auc": round(float(np.mean(aucs)), 4) if aucs else None,
            "phrases": len(aucs),
            "top1": round(hits / cases, 4) if cases else None,
            "cases": cases,
            "per_phrase": {t: round(float(v), 4) for t, v in per_phrase.items()},
        }
    return out


class _Rgb:
    """The part of ``sim.render.Views`` a CLIP scorer reads (no mujoco import)."""

    def __init__(self, rgb: np.ndarray) -> None:
        self.rgb = rgb
        self.segmentation = None


def clip_score_fn(scorer: Any, data: GroundingData, chunk: int = 512) -> ScoreFn:
    """Scores of a :class:`~navigator.scorers.clip.ClipScorer` on stored images."""

    def fn(indices: np.ndarray, phrases: list[str]) -> np.ndarray:
        parts = []
        for a in range(0, len(indices), chunk):
            rgb = data.images[indices[a : a + chunk]]
            scorer.begin_episode()
            parts.append(scorer.score(_Rgb(rgb), phrases))
        return np.concatenate(parts) if parts else np.zeros((0, len(phrases)))

    return fn


def oracle_score_fn(data: GroundingData, reference_share: float = 0.05) -> ScoreFn:
    """The semantic oracle's score, share / (share + reference_share), from stored shares:
    the oracle's own phrase matching over the scene's things instead of geoms."""
    scorers: dict[str, tuple[SemanticScorer, dict[str, int]]] = {}
    for name, entry in data.scenes.items():
        ids = {tid: k for k, tid in enumerate(sorted(entry.things))}
        labels = {
            ids[tid]: GeomLabel(names=(t.name,), colors=t.colors) for tid, t in entry.things.items()
        }
        scorers[name] = (SemanticScorer(labels, len(ids), reference_share), ids)

    def fn(indices: np.ndarray, phrases: list[str]) -> np.ndarray:
        out = np.zeros((len(indices), len(phrases)))
        for row, i in enumerate(indices):
            rec = data.records[int(i)]
            sc, ids = scorers[rec.scene]
            share = np.zeros(sc.n_geoms + 1)
            for tid, s in rec.shares.items():
                share[ids[tid] + 1] = s
            for col, p in enumerate(phrases):
                v = float(share @ sc.matches(p))
                out[row, col] = v / (v + reference_share)
        return out

    return fn


def validate(
    model: Any, tokenizer: Any, data: GroundingData, indices: np.ndarray
) -> dict[str, dict[str, Any]]:
    """Grounding metrics of a model in training on held-out views (the run card's numbers)."""
    from clipnav.navigator.scorers.clip import ClipScorer

    scorer = ClipScorer.from_model(model, None, tokenizer, "validation", image_cache_size=0)
    with torch.autocast("cpu", enabled=False):
        result = grounding_metrics(clip_score_fn(scorer, data), data, indices, phrases_for(data))
    model.train(False)
    return result


def learned_scorer(run: Path, precision: Precision) -> tuple[ClipScorer, PrecisionChoice]:
    """The grounder of run directory ``run`` scoring at inference ``precision``, and the
    precision that runs with why (recorded beside what it scored)."""
    from clipnav.navigator.scorers.clip import ClipConfig
    from clipnav.navigator.scorers.learned import load_run_scorer
    from clipnav.navigator.scorers.precision import precision_choice

    scorer = load_run_scorer(
        ClipConfig(pretrained=str(run), image_cache_size=0, precision=precision)
    )
    return scorer, precision_choice(precision)


def evaluate_run(
    run: Path, data_dirs: Sequence[Path], out: Path, precision: Precision = "auto"
) -> dict[str, Any]:
    """Learned, untrained and oracle metrics on every split of every data directory;
    writes ``out/grounding.json`` and ``out/grounding.md``. The learned and untrained
    models score at inference ``precision`` (``auto``: what ``clipnav eval`` runs on this
    machine); the result records the one that ran, and why."""
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
    from clipnav.navigator.scorers.learned import load_run

    learned_run = load_run(run)
    learned, choice = learned_scorer(run, precision)
    torch.manual_seed(0)
    untrained = ClipScorer.load(
        ClipConfig(
            model_name=str(learned_run.model_config),
            pretrained=None,
            image_cache_size=0,
            precision=precision,
        )
    )
    rows = []
    for d in data_dirs:
        data = load_data(Path(d))
        phrases = phrases_for(data)
        for split in sorted({e.split for e in data.scenes.values()}):
            idx = data.split_indices(split)
            styles = sorted({data.scenes[data.records[int(i)].scene].style for i in idx})
            for name, fn in (
                (learned.name, clip_score_fn(learned, data)),
                ("untrained", clip_score_fn(untrained, data)),
                ("semantic-oracle", oracle_score_fn(data)),
            ):
                rows.append(
                    {
                        "scorer": name,
                        "data": str(d),
                        "split": split,
                        "styles": styles,
                        "views": int(len(idx)),
                        "metrics": grounding_metrics(fn, data, idx, phrases),
                    }
                )
    result = {
        "run": str(run),
        "card": learned_run.card.get("data"),
        "precision": choice.precision,
        "precision_reason": choice.reason,
        "rows": rows,
    }
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "grounding.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "grounding.md").write_text(format_table(result) + "\n")
    return result


def format_table(result: dict[str, Any]) -> str:
    """Markdown: one row per scorer and split, AUC and top-1 per phrase type; then the
    learned grounder's room AUC per room type and split."""
    head = "| scorer | split | views | " + " | ".join(f"{k} AUC | {k} top-1" for k in PHRASE_TYPES)
    lines = []
    if "precision" in result:
        lines += [f"Inference precision {result['precision']} ({result['precision_reason']}).", ""]
    lines += [head + " |", "|---|---|---:|" + "---:|" * (2 * len(PHRASE_TYPES))]
    for r in result["rows"]:
        m = r["metrics"]
        cells = " | ".join(f"{_fmt(m[k]['auc'])} | {_fmt(m[k]['top1'])}" for k in PHRASE_TYPES)
        lines.append(f"| {r['scorer']} | {r['split']} | {r['views']} | {cells} |")
    lines += ["", "Room AUC per room type (the learned grounder):", ""]
    for r in result["rows"]:
        if r["scorer"] in ("untrained", "semantic-oracle"):
            continue
        rooms = r["metrics"]["room"].get("per_phrase", {})
        cells = ", ".join(f"{t.removeprefix('the ')} {v:.2f}" for t, v in rooms.items())
        lines.append(f"- {r['split']}: {cells or 'n/a'}")
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"
