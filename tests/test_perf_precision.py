"""Per-precision bench rows (tools/bench_precision.py): the fidelity measures against hand
computation, and the rows present and computed on the tiny model (never timed here)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import open_clip
import pytest
import torch
from clipnav.navigator.scorers.clip import ClipScorer
from clipnav.sim.errors import ConfigError
from clipnav.tools.perf.precision import (
    KEYPHRASES,
    PRECISION_ROWS,
    bench_precision,
    chosen_views,
    embedding_cosines,
    format_precision_rows,
    precision_scorers,
    top2_margins,
    view_agreement,
)

from tests.tiny_clip import TINY_CLIP_CONFIG

TINY = "clipnav-tiny-bench-precision"


@pytest.fixture(scope="module", autouse=True)
def tiny_model_config() -> Iterator[None]:
    open_clip.factory._MODEL_CONFIGS[TINY] = TINY_CLIP_CONFIG
    yield
    del open_clip.factory._MODEL_CONFIGS[TINY]


def fp32_scorer() -> ClipScorer:
    torch.manual_seed(0)
    model = open_clip.create_model(TINY)
    return ClipScorer.from_model(model, None, open_clip.get_tokenizer(TINY), "clip:tiny/random")


def test_chosen_views_and_agreement_by_hand() -> None:
    # 2 renders x 3 views x 2 phrases
    ref = np.array([[[0.1, 0.9], [0.5, 0.2], [0.3, 0.1]], [[0.2, 0.2], [0.1, 0.3], [0.6, 0.1]]])
    np.testing.assert_array_equal(chosen_views(ref), [[1, 0], [2, 1]])
    other = ref.copy()
    other[0, 2, 0] = 0.55  # render 0, phrase 0: view 2 now wins
    assert view_agreement(ref, ref) == 1.0
    assert view_agreement(ref, other) == 0.75  # 3 of the 4 (render, phrase) pairs agree
    np.testing.assert_allclose(top2_margins(ref), [[0.2, 0.7], [0.4, 0.1]])


def test_ties_choose_the_first_view() -> None:
    np.testing.assert_array_equal(chosen_views(np.full((1, 4, 1), 0.5)), [[0]])


def test_fidelity_inputs_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"must be \(n_renders, n_views, n_phrases\)"):
        chosen_views(np.zeros((4, 2)))
    with pytest.raises(ConfigError, match="differ in shape"):
        view_agreement(np.zeros((1, 4, 2)), np.zeros((1, 4, 3)))
    with pytest.raises(ConfigError, match=r"two \[n, D\] arrays"):
        embedding_cosines(np.zeros((2, 3)), np.zeros((3, 3)))


def test_embedding_cosines_by_hand() -> None:
    a = np.array([[1.0, 0.0], [0.0, 2.0]])
    b = np.array([[1.0, 1.0], [0.0, -1.0]])
    np.testing.assert_allclose(embedding_cosines(a, b), [1 / np.sqrt(2), -1.0])


def test_precision_scorers_share_the_fp32_weights() -> None:
    fp32 = fp32_scorer()
    scorers = precision_scorers(fp32)
    assert list(scorers) == list(PRECISION_ROWS) and scorers["fp32"] is fp32
    assert {p: s.precision for p, s in scorers.items()} == {p: p for p in PRECISION_ROWS}
    w = fp32.model.visual.conv1.weight.detach()
    np.testing.assert_array_equal(
        scorers["bf16"].model.visual.conv1.weight.detach().float().numpy(),
        w.bfloat16().float().numpy(),
    )
    with pytest.raises(ConfigError, match="must run fp32, got 'bf16'"):
        precision_scorers(scorers["bf16"])


def test_rows_are_present_and_computed() -> None:
    fp32 = fp32_scorer()
    rng = np.random.default_rng(0)
    renders = [rng.integers(0, 256, (4, 64, 64, 3), dtype=np.uint8) for _ in range(3)]
    r = bench_precision(fp32, renders, threads=(1,), repeats=1, auto="fp32")
    assert r["weights"] == "clip:tiny/random" and r["renders"] == 3
    assert r["phrases"] == list(KEYPHRASES)
    assert set(r["timings"]) == {"1_thread"}
    for p in PRECISION_ROWS:
        t = r["timings"]["1_thread"][p]
        assert t["score_ms"] > 0 and t["floor_ms"] > 0 and t["ratio"] > 0
    fid = r["fidelity"]
    assert fid["fp32"]["agreement"] == 1.0 and fid["fp32"]["max_score_diff"] == 0.0
    assert fid["fp32"]["cosine_min"] == pytest.approx(1.0, abs=1e-6)
    assert fid["fp32"]["flipped_fp32_margin_max"] == 0.0
    for p in ("bf16", "int8"):
        assert fid[p]["pairs"] == 3 * len(KEYPHRASES)
        assert 0.999 < fid[p]["cosine_min"] < 1.0  # computed, and not fp32 again
        assert 0.0 < fid[p]["max_score_diff"] < 0.05
        assert 0.0 <= fid[p]["agreement"] <= 1.0
    # the agreement is the hand definition applied to the scorers' own scores
    from clipnav.sim.types import Views

    s = precision_scorers(fp32)
    scores = {p: np.stack([s[p].score(Views(rgb=x), KEYPHRASES) for x in renders]) for p in s}
    assert fid["bf16"]["agreement"] == view_agreement(scores["fp32"], scores["bf16"])
    lines = format_precision_rows(r)
    assert [line.split()[:2] for line in lines[2:5]] == [[p, "1"] for p in PRECISION_ROWS]
    assert lines[1].split()[:3] == ["precision", "threads", "ms"]
    assert lines[5].startswith("  bf16 targets: ratio ")
    assert "random weights" in lines[0]


def test_bench_precision_checks_its_sizes() -> None:
    with pytest.raises(ConfigError, match="repeats and threads must be >= 1"):
        bench_precision(fp32_scorer(), [], threads=(1,), repeats=0)
    with pytest.raises(ConfigError, match="at least one four-view render"):
        bench_precision(fp32_scorer(), [], threads=(1,), repeats=1)
