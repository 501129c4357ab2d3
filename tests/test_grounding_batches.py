"""Training batches: whole poses, excluded pairs by hand, one batch per (seed, step) in
any process."""

from __future__ import annotations

import numpy as np
import torch
from clipnav.tools.grounding.batches import Batcher, CachedTokenizer, batch_stream
from clipnav.tools.grounding.config import TrainConfig
from clipnav.tools.grounding.model import build_model
from clipnav.tools.grounding.shards import load_data
from clipnav.tools.grounding.train import tokenizer_for

from tests.grounding_fixtures import write_tiny_config, write_tiny_data


def _batcher(tmp_path, train_views=16):
    data = load_data(write_tiny_data(tmp_path / "data", train_views=train_views, val_views=0))
    cfg = write_tiny_config(tmp_path / "m.json")
    model = build_model(cfg, "m", None)
    return Batcher(data, data.split_indices("train"), model, 32), tokenizer_for(cfg, "m", None)


def test_half_the_batch_is_whole_poses_the_rest_other_views(tmp_path):
    batcher, _ = _batcher(tmp_path, train_views=32)  # 8 poses of 4 views
    rows = batcher.draw_rows(np.random.default_rng(3), batch=12, pose_groups=0.5)
    assert len(rows) == len(set(rows.tolist())) == 12
    poses = [batcher.data.records[int(batcher.indices[r])].pose for r in rows]
    assert poses[0] == poses[1] == poses[2] == poses[3] != poses[4] == poses[5]  # 6 = 4 + 2
    whole = {tuple(sorted(g.tolist())) for g in batcher.poses}
    assert tuple(sorted(rows[:4].tolist())) in whole
    again = batcher.draw_rows(np.random.default_rng(3), batch=12, pose_groups=0.5)
    np.testing.assert_array_equal(rows, again)
    uniform = batcher.draw_rows(np.random.default_rng(3), batch=12, pose_groups=0.0)
    np.testing.assert_array_equal(uniform, np.random.default_rng(3).choice(32, 12, replace=False))


def test_a_caption_true_of_another_view_is_excluded_there(tmp_path):
    batcher, _ = _batcher(tmp_path)  # view i shows only CATEGORIES[i % 8], white
    claims = [("object:sofa",), ("object:sofa:white",), ("object:bed",), ()]
    exclude = batcher.exclusions(np.array([0, 8, 1, 9]), claims)  # sofa, sofa, bed, bed
    expected = [
        [False, True, False, False],
        [True, False, False, False],
        [False, False, False, False],  # no key: nothing excluded
        [False, False, True, False],
    ]
    assert exclude.tolist() == expected


def test_a_step_s_batch_is_the_same_in_a_background_process(tmp_path):
    batcher, tokenizer = _batcher(tmp_path)
    config = TrainConfig(batch=8, threads=None, pose_groups=0.5, exclude_true=True)
    here = list(batch_stream(batcher, config, tokenizer, 2, 5, workers=0))
    there = list(batch_stream(batcher, config, tokenizer, 2, 5, workers=2))
    assert [b.step for b in here] == [b.step for b in there] == [2, 3, 4]
    for a, b in zip(here, there, strict=True):
        assert a.texts == b.texts and torch.equal(a.images, b.images)
        assert torch.equal(a.tokens, b.tokens) and torch.equal(a.inverse, b.inverse)
        assert a.exclude is not None and torch.equal(a.exclude, b.exclude)
    first = here[0]
    distinct = list(dict.fromkeys(first.texts))
    assert torch.equal(first.tokens, tokenizer(distinct))
    assert [distinct[int(k)] for k in first.inverse] == first.texts
    assert not first.exclude.diagonal().any()


def test_the_cached_tokenizer_gives_the_tokenizer_s_tokens(tmp_path):
    _, tokenizer = _batcher(tmp_path)
    cached = CachedTokenizer(tokenizer)
    texts = ["the sofa", "a bed", "the sofa"]
    assert torch.equal(cached(texts), tokenizer(texts))
    assert torch.equal(cached(["a bed"]), tokenizer(["a bed"])) and len(cached.cache) == 2


def test_the_default_batch_is_plain_cliploss(tmp_path):
    batcher, tokenizer = _batcher(tmp_path)
    (batch,) = batch_stream(batcher, TrainConfig(batch=8, threads=None), tokenizer, 0, 1, workers=0)
    assert batch.exclude is None  # every other caption is a negative
