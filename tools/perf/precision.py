"""`clipnav bench` rows per CLIP precision: speed against the fp32 floor, and fidelity.

For each precision (``fp32``, ``bf16``, ``int8``; see :mod:`navigator.scorers.precision`):

- ms for four views: ``ClipScorer.score`` on four views never seen before, timed in pairs
  with the **fp32 eager floor** (bare open_clip ``encode_image`` of the fp32 model on the
  same, already preprocessed batch) in the same run; ratio = median of the paired ratios;
- cosine of image embeddings to fp32 (min and mean over a fixed set of rendered views);
- **agreement of the CLIP-chosen view**: over a fixed set of four-view renders and a
  fixed list of keyphrases, the share of (render, keyphrase) pairs where the view with the
  highest grounding score (argmax of KGS over the four views) is the one fp32 chooses.

The weights are what the scorer was loaded with: random unless a checkpoint is given (the
scorer's name says which, and so does the row).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from clipnav.sim.errors import ConfigError
from clipnav.tools.perf.floors import BenchConfig, _interleaved, _ms, _paired_ratio, _poses

PRECISION_ROWS = ("fp32", "bf16", "int8")
KEYPHRASES: tuple[str, ...] = (
    "the kitchen",
    "the kitchen sink",
    "a bed",
    "the bedroom",
    "the bathroom",
    "a sofa",
    "the living room",
    "a table",
    "a window",
    "a door",
    "the hallway",
    "a plant",
)
"""The fixed keyphrases of the agreement row (apartment vocabulary)."""
TARGETS = {"bf16_ratio_1_thread": 0.4, "agreement": 0.99, "cosine": 0.999}


def chosen_views(scores: np.ndarray) -> np.ndarray:
    """(n_renders, n_views, n_phrases) scores -> (n_renders, n_phrases) int: the index of
    the view with the highest score per render and phrase (first one on ties)."""
    s = np.asarray(scores)
    if s.ndim != 3:
        raise ConfigError(f"scores must be (n_renders, n_views, n_phrases), got shape {s.shape}")
    return np.argmax(s, axis=1)


def view_agreement(reference: np.ndarray, scores: np.ndarray) -> float:
    """Share of (render, phrase) pairs whose chosen view (:func:`chosen_views`) is the same
    under ``scores`` as under ``reference``; both (n_renders, n_views, n_phrases)."""
    a, b = np.asarray(reference), np.asarray(scores)
    if a.shape != b.shape:
        raise ConfigError(f"score arrays differ in shape: {a.shape} vs {b.shape}")
    return float(np.mean(chosen_views(a) == chosen_views(b)))


def top2_margins(scores: np.ndarray) -> np.ndarray:
    """(n_renders, n_views, n_phrases) -> (n_renders, n_phrases): best minus second-best
    view score, i.e. how close the choice was (0: a tie)."""
    s = np.sort(np.asarray(scores, np.float64), axis=1)
    return s[:, -1] - s[:, -2]


def embedding_cosines(reference: np.ndarray, emb: np.ndarray) -> np.ndarray:
    """Row-wise cosine of two [n, D] embedding arrays (float64)."""
    a, b = np.asarray(reference, np.float64), np.asarray(emb, np.float64)
    if a.shape != b.shape or a.ndim != 2:
        raise ConfigError(f"embeddings must be two [n, D] arrays, got {a.shape} and {b.shape}")
    return np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))


def precision_scorers(fp32: Any, precisions: Sequence[str] = PRECISION_ROWS) -> dict[str, Any]:
    """One ClipScorer per precision over the same fp32 weights as ``fp32`` (a fp32
    ClipScorer): the others run converted copies of its model."""
    from clipnav.navigator.scorers.clip import ClipScorer

    if fp32.precision != "fp32":
        raise ConfigError(f"the reference scorer must run fp32, got {fp32.precision!r}")
    if "fp32" not in precisions:
        raise ConfigError(f"precisions must include 'fp32' (the reference), got {precisions}")
    out: dict[str, Any] = {}
    for p in precisions:
        if p == "fp32":
            out[p] = fp32
            continue
        out[p] = ClipScorer.from_model(
            fp32.model,
            None,
            fp32.tokenizer,
            fp32.name,
            device=str(fp32.device),
            image_cache_size=fp32.image_cache_size,
            neutral_prompts=fp32.neutral_prompts,
            precision=p,
        )
    return out


def _fidelity(
    scorers: Mapping[str, Any], renders: Sequence[np.ndarray], phrases: Sequence[str]
) -> dict[str, dict[str, float]]:
    """Cosine to fp32 and chosen-view agreement with fp32 for each scorer."""
    from clipnav.sim.types import Views

    emb: dict[str, np.ndarray] = {}
    scores: dict[str, np.ndarray] = {}
    for p, s in scorers.items():
        s.begin_episode()
        emb[p] = np.concatenate([s.image_embeddings(r) for r in renders])  # [4 n, D]
        scores[p] = np.stack([s.score(Views(rgb=r), phrases) for r in renders])
        s.begin_episode()
    ref = scores["fp32"]
    margin = top2_margins(ref)  # how decided fp32's own choice was, per pair
    out: dict[str, dict[str, float]] = {}
    for p in scorers:
        cos = embedding_cosines(emb["fp32"], emb[p])
        flipped = chosen_views(ref) != chosen_views(scores[p])
        out[p] = {
            "cosine_min": float(cos.min()),
            "cosine_mean": float(cos.mean()),
            "agreement": view_agreement(ref, scores[p]),
            "pairs": int(flipped.size),
            "max_score_diff": float(np.abs(scores[p] - ref).max()),
            # the closest-run choices are the ones a precision can flip: the widest fp32
            # margin among the flipped pairs, next to the median margin of all pairs
            "flipped_fp32_margin_max": float(margin[flipped].max()) if flipped.any() else 0.0,
            "fp32_margin_median": float(np.median(margin)),
        }
    return out


def _timings(
    scorers: Mapping[str, Any], image_size: tuple[int, int], repeats: int, seed: int
) -> dict[str, dict[str, float]]:
    """Per precision: ms of score() on 4 unseen views and of the fp32 floor, paired."""
    import torch
    from clipnav.sim.types import Views

    h, w = image_size
    rng = np.random.default_rng(seed)
    batches = [rng.integers(0, 256, (4, h, w, 3), dtype=np.uint8) for _ in range(repeats + 1)]
    floor_model = scorers["fp32"].model
    ready = [scorers["fp32"].preprocess(b) for b in batches]  # [4, 3, h, w] float32 each
    phrases = ["the kitchen sink", "clean the sink"]
    out: dict[str, dict[str, float]] = {}
    for p, scorer in scorers.items():

        def ours(i: int, s: Any = scorer) -> None:
            s.score(Views(rgb=batches[i]), phrases)

        def floor(i: int) -> None:
            with torch.inference_mode():
                floor_model.encode_image(ready[i], normalize=True)

        scorer.begin_episode()
        a, b = _interleaved(repeats, ours, floor)
        scorer.begin_episode()
        out[p] = {"score_ms": _ms(a), "floor_ms": _ms(b), "ratio": _paired_ratio(a, b)}
    return out


def render_fixed_views(env: Any, n: int, seed: int) -> list[np.ndarray]:
    """n four-camera renders, (4, H, W, 3) uint8 each, at navigable poses with random yaw
    drawn from ``seed`` (the same set for every precision)."""
    return [env.teleport(pose).views.rgb.copy() for pose in _poses(env, n, seed)]


def bench_precision(
    fp32: Any,
    renders: Sequence[np.ndarray],
    *,
    threads: Sequence[int] = (1,),
    repeats: int = 8,
    seed: int = 0,
    phrases: Sequence[str] = KEYPHRASES,
    precisions: Sequence[str] = PRECISION_ROWS,
    auto: str | None = None,
) -> dict[str, Any]:
    """The per-precision rows: timings for each torch thread count in ``threads``
    (``torch.set_num_threads``; restored after), and fidelity on ``renders``.

    fp32: a ClipScorer at fp32 (its weights are every row's weights). auto: what
    ``precision='auto'`` resolves to here (reported). Returns a JSON-able dict.
    """
    import torch

    if repeats < 1 or not threads or min(threads) < 1:
        raise ConfigError(f"repeats and threads must be >= 1, got {repeats}, {threads}")
    if not renders:
        raise ConfigError("bench_precision needs at least one four-view render")
    scorers = precision_scorers(fp32, precisions)
    before = torch.get_num_threads()
    timings: dict[str, Any] = {}
    try:
        for t in threads:
            torch.set_num_threads(t)
            timings[f"{t}_thread{'s' * (t > 1)}"] = _timings(
                scorers, fp32.image_size, repeats, seed
            )
    finally:
        torch.set_num_threads(before)
    rows = _fidelity(scorers, renders, phrases)
    return {
        "weights": fp32.name,
        "auto": auto,
        "renders": len(renders),
        "phrases": list(phrases),
        "fidelity": rows,
        "timings": timings,
        "targets": dict(TARGETS),
    }


def bench_precision_rows(env: Any, fp32: Any, cfg: BenchConfig) -> dict[str, Any]:
    """The rows for `clipnav bench`: ``cfg.precision_renders`` renders of ``env`` (seeded
    by ``cfg.seed``), timings on 1 and ``cfg.worker_count`` threads, ``cfg.repeats`` pairs."""
    from clipnav.navigator.scorers.precision import precision_choice

    renders = render_fixed_views(env, cfg.precision_renders, cfg.seed + 2)
    threads = tuple(dict.fromkeys((1, cfg.worker_count)))
    auto = precision_choice("auto", fp32.device)
    rows = bench_precision(
        fp32,
        renders,
        threads=threads,
        repeats=cfg.repeats,
        seed=cfg.seed,
        precisions=cfg.precisions,
        auto=auto.precision,
    )
    return {**rows, "auto_reason": auto.reason, "emulated": emulated_rows(cfg.precisions, fp32)}


def emulated_rows(precisions: Sequence[str], fp32: Any) -> list[str]:
    """The precisions of ``precisions`` that run emulated here: bf16 on a CPU without
    native bf16 matmul (``auto`` never picks those)."""
    from clipnav.navigator.scorers.capability import probe_cpu

    if fp32.device.type != "cpu" or probe_cpu().native_bf16_matmul:
        return []
    return [p for p in precisions if p == "bf16"]


def row_label(precision: str, emulated: Sequence[str]) -> str:
    """``"bf16 (emulated)"`` for an emulated precision, else the precision."""
    return f"{precision} (emulated)" if precision in emulated else precision


def weights_label(scorer_name: str) -> str:
    """``"clip:ViT-B-32/random"`` -> ``"random weights"``; else ``"weights <label>"``."""
    label = scorer_name.rsplit("/", 1)[-1]
    return "random weights" if label == "random" else f"weights {label}"


def format_precision_rows(r: Mapping[str, Any]) -> list[str]:
    """Printed lines: one per precision and thread count, then the targets of bf16."""
    emulated = r.get("emulated", [])
    lines = [
        f"CLIP precision ({r['weights']}, {weights_label(r['weights'])}; auto = {r['auto']} "
        f"on this CPU, {r.get('auto_reason', '')}): score of 4 unseen views vs the fp32 eager "
        f"floor (bare encode_image) in pairs; cosine and chosen-view agreement with fp32 on "
        f"{r['renders']} renders x {len(r['phrases'])} keyphrases",
        f"  {'precision':<16}{'threads':>8}{'ms':>9}{'floor':>9}{'ratio':>8}"
        f"{'cos min':>10}{'agree':>8}",
    ]
    for label, rows in r["timings"].items():
        n = label.split("_")[0]
        for p, row in rows.items():
            fid = r["fidelity"][p]
            lines.append(
                f"  {row_label(p, emulated):<16}{n:>8}{row['score_ms']:>9.1f}"
                f"{row['floor_ms']:>9.1f}{row['ratio']:>8.3f}{fid['cosine_min']:>10.5f}"
                f"{100 * fid['agreement']:>7.1f}%"
            )
    t, fid, one = r["targets"], r["fidelity"], r["timings"].get("1_thread", {})
    if "bf16" in fid and "bf16" in one:
        b = fid["bf16"]
        checks = (
            (f"ratio {one['bf16']['ratio']:.3f} <= {t['bf16_ratio_1_thread']} on 1 thread",
             one["bf16"]["ratio"] <= t["bf16_ratio_1_thread"]),
            (f"agreement {100 * b['agreement']:.1f}% >= {100 * t['agreement']:.0f}%",
             b["agreement"] >= t["agreement"]),
            (f"cosine {b['cosine_min']:.5f} >= {t['cosine']}", b["cosine_min"] >= t["cosine"]),
        )  # fmt: skip
        where = (
            f" (bf16 is emulated on this CPU: auto runs {r['auto']})" if "bf16" in emulated else ""
        )
        lines.append(
            f"  bf16 targets{where}: "
            + "; ".join(f"{c} {'yes' if ok else 'NO'}" for c, ok in checks)
        )
    for p, f in fid.items():
        if p != "fp32" and f["agreement"] < 1.0:
            lines.append(
                f"  {p}: the choices it flips had fp32 top-2 margins <= "
                f"{f['flipped_fp32_margin_max']:.4f} (median margin of all pairs "
                f"{f['fp32_margin_median']:.4f}; largest score change {f['max_score_diff']:.4f})"
            )
    return lines
