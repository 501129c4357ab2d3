"""The grounder's model helpers: the trimmed text tower gives encode_text's numbers."""

from __future__ import annotations

import torch
from clipnav.tools.grounding.model import build_model, text_features, trims_text
from clipnav.tools.grounding.train import tokenizer_for

from tests.grounding_fixtures import write_tiny_config

CAPTIONS = ["the sofa", "a bedroom with a blue bed", "make the bed", "the kitchen"]


def test_text_features_equal_encode_text_and_its_gradients(tmp_path):
    cfg = write_tiny_config(tmp_path / "m.json")
    torch.manual_seed(0)
    model = build_model(cfg, "m", None)
    model.train()
    tokens = tokenizer_for(cfg, "m", None)(CAPTIONS)  # [4, 16]
    assert trims_text(model)
    assert int(tokens.argmax(dim=-1).max()) + 1 == 8  # the longest caption: 6 words + 2

    def run(fn):
        model.zero_grad()
        out = fn(tokens)
        (out * torch.arange(out.shape[1])).sum().backward()
        grads = [p.grad.clone() for p in model.parameters() if p.grad is not None]
        return out.detach(), grads

    ref, ref_grads = run(lambda t: model.encode_text(t, normalize=True))
    ours, our_grads = run(lambda t: text_features(model, t))
    assert ours.shape == ref.shape == (4, 16)
    assert torch.allclose(ours, ref, atol=1e-6)
    assert len(our_grads) == len(ref_grads)
    pairs = zip(our_grads, ref_grads, strict=True)
    assert max(float((a - b).abs().max() / b.abs().max()) for a, b in pairs) < 1e-5  # rounding


def test_a_text_tower_without_a_causal_mask_runs_whole(tmp_path):
    cfg = write_tiny_config(tmp_path / "m.json")
    model = build_model(cfg, "m", None)
    model.attn_mask = None  # every position would see the padding: no trimming
    assert not trims_text(model)
    tokens = tokenizer_for(cfg, "m", None)(CAPTIONS)
    assert torch.equal(text_features(model, tokens), model.encode_text(tokens, normalize=True))
