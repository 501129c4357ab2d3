"""CLIP scorer on a tiny randomly initialised open_clip model (navigator/scorers/clip.py)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import open_clip
import pytest
import torch
from clipnav.navigator.scorers import GroundingScorer, ScorerError
from clipnav.navigator.scorers.clip import (
    DEFAULT_NEUTRAL_PROMPTS,
    ClipConfig,
    ClipModelError,
    ClipScorer,
    ClipWeightsError,
)
from clipnav.sim.errors import ConfigError
from clipnav.sim.types import Views
from PIL import Image

from tests.tiny_clip import TINY_CLIP_CONFIG

TINY = "clipnav-tiny"
PHRASES = ["go to the kitchen", "enter the second bedroom", "a blue towel"]


@pytest.fixture(scope="module", autouse=True)
def tiny_model_config() -> Iterator[None]:
    torch.set_num_threads(1)
    open_clip.factory._MODEL_CONFIGS[TINY] = TINY_CLIP_CONFIG
    yield
    del open_clip.factory._MODEL_CONFIGS[TINY]


@pytest.fixture
def scorer() -> ClipScorer:
    torch.manual_seed(0)
    return ClipScorer.load(
        ClipConfig(model_name=TINY, pretrained=None, threads=1, precision="fp32")
    )


def views(seed: int = 0, size: tuple[int, int] = (64, 64), n: int = 4) -> Views:
    rng = np.random.default_rng(seed)
    return Views(rgb=rng.integers(0, 256, (n, *size, 3), dtype=np.uint8))


def count_image_forwards(scorer: ClipScorer) -> list[tuple[int, ...]]:
    """Input shapes of every forward pass of the image tower, appended as they happen."""
    calls: list[tuple[int, ...]] = []
    scorer.model.visual.register_forward_hook(lambda m, inp, out: calls.append(tuple(inp[0].shape)))
    return calls


def test_shape_range_and_interface(scorer: ClipScorer) -> None:
    g = scorer.score(views(), PHRASES)
    assert g.shape == (4, 3) and g.dtype == np.float64
    assert np.all((g >= 0) & (g <= 1))
    assert isinstance(scorer, GroundingScorer)
    assert scorer.name == "clip:clipnav-tiny/random"
    assert not scorer.is_oracle and not scorer.needs_segmentation
    assert scorer.image_size == (64, 64)


def test_score_is_the_two_way_softmax_against_the_neutral_prompts(scorer: ClipScorer) -> None:
    v = views(1)
    g = scorer.score(v, PHRASES)
    model, tok = scorer.model, open_clip.get_tokenizer(TINY)
    with torch.no_grad():
        x = torch.from_numpy(v.rgb).permute(0, 3, 1, 2).float() / 255.0
        mean = torch.tensor(open_clip.OPENAI_DATASET_MEAN).view(1, 3, 1, 1)
        std = torch.tensor(open_clip.OPENAI_DATASET_STD).view(1, 3, 1, 1)
        img = model.encode_image((x - mean) / std, normalize=True)  # [4, D]
        txt = model.encode_text(tok(PHRASES), normalize=True)  # [3, D]
        neutral = model.encode_text(tok(list(DEFAULT_NEUTRAL_PROMPTS)), normalize=True).mean(0)
        neutral = neutral / neutral.norm()
        scale = model.logit_scale.exp()
        for j in range(len(PHRASES)):
            pair = torch.stack([img @ txt[j], img @ neutral], dim=1) * scale  # [4, 2]
            expected = torch.softmax(pair.double(), dim=1)[:, 0].numpy()
            np.testing.assert_allclose(g[:, j], expected, rtol=1e-5, atol=1e-6)


def test_one_batched_image_forward_and_image_cache(scorer: ClipScorer) -> None:
    calls = count_image_forwards(scorer)
    v = views(2)
    first = scorer.score(v, PHRASES)
    assert calls == [(4, 3, 64, 64)]  # all four views in one pass
    again = scorer.score(v, PHRASES[:1])
    assert calls == [(4, 3, 64, 64)]  # revisited pose: no image forward at all
    np.testing.assert_array_equal(again, first[:, :1])
    stats = scorer.cache_stats
    assert (stats.image_hits, stats.image_misses) == (4, 4)
    changed = v.rgb.copy()
    changed[3, 0, 0, 0] ^= 1  # one pixel of one view
    scorer.score(Views(rgb=changed), PHRASES)
    assert calls == [(4, 3, 64, 64), (1, 3, 64, 64)]
    assert scorer.cache_stats.image_hits == 7


def test_image_cache_is_a_bounded_lru() -> None:
    torch.manual_seed(0)
    s = ClipScorer.load(
        ClipConfig(model_name=TINY, pretrained=None, image_cache_size=2, precision="fp32")
    )
    calls = count_image_forwards(s)
    v = views(3)
    s.score(v, PHRASES)  # caches views 2 and 3 only
    s.score(Views(rgb=v.rgb[2:]), PHRASES)
    assert calls == [(4, 3, 64, 64)]
    s.score(Views(rgb=v.rgb[:1]), PHRASES)  # evicted: encoded again
    assert calls == [(4, 3, 64, 64), (1, 3, 64, 64)]
    assert len(s._images) == 2


def test_text_cache_hits(scorer: ClipScorer) -> None:
    scorer.score(views(), PHRASES[:2])
    assert (scorer.cache_stats.text_hits, scorer.cache_stats.text_misses) == (0, 2)
    scorer.score(views(), PHRASES[:2])
    assert (scorer.cache_stats.text_hits, scorer.cache_stats.text_misses) == (2, 2)
    scorer.score(views(), [PHRASES[0], PHRASES[2]])
    assert (scorer.cache_stats.text_hits, scorer.cache_stats.text_misses) == (3, 3)
    scorer.clear_caches()
    assert scorer.cache_stats.text_hits == 0 and not scorer._text


def test_resizes_like_the_open_clip_eval_transform(scorer: ClipScorer) -> None:
    _, _, transform = open_clip.create_model_and_transforms(TINY, pretrained=None)
    yy, xx = np.mgrid[0:80, 0:100]
    img = np.stack([xx * 2.5, yy * 3.0, (xx + yy) * 1.4], axis=-1).clip(0, 255).astype(np.uint8)
    ours = scorer.preprocess(img[None])[0]  # [3, 64, 64]
    theirs = transform(Image.fromarray(img))  # [3, 64, 64]
    assert ours.shape == theirs.shape == (3, 64, 64)
    assert float((ours - theirs).abs().max()) < 0.02  # PIL resizes in uint8 (rounding)
    same = scorer.preprocess(np.full((1, 64, 64, 3), 255, np.uint8))[0]
    mean, std = open_clip.OPENAI_DATASET_MEAN, open_clip.OPENAI_DATASET_STD
    expected = torch.tensor([(1 - m) / s for m, s in zip(mean, std, strict=True)])
    torch.testing.assert_close(same[:, 0, 0], expected)


def test_non_square_renders_are_scored(scorer: ClipScorer) -> None:
    calls = count_image_forwards(scorer)
    g = scorer.score(views(4, size=(48, 80)), PHRASES)
    assert g.shape == (4, 3)
    assert calls == [(4, 3, 64, 64)]


def test_threads_setting_is_applied() -> None:
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        ClipScorer.load(ClipConfig(model_name=TINY, pretrained=None, threads=1))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_checkpoint_round_trip(scorer: ClipScorer, tmp_path: Path) -> None:
    path = tmp_path / "tiny.pt"
    torch.save(scorer.model.state_dict(), path)
    loaded = ClipScorer.load(ClipConfig(model_name=TINY, pretrained=str(path), precision="fp32"))
    assert loaded.name == "clip:clipnav-tiny/tiny.pt"
    v = views(5)
    np.testing.assert_array_equal(loaded.score(v, PHRASES), scorer.score(v, PHRASES))
    torch.manual_seed(1)
    other = ClipScorer.load(ClipConfig(model_name=TINY, pretrained=None, precision="fp32"))
    assert not np.allclose(other.score(v, PHRASES), scorer.score(v, PHRASES))


def test_from_model(scorer: ClipScorer) -> None:
    wrapped = ClipScorer.from_model(
        scorer.model, None, open_clip.get_tokenizer(TINY), "clip:tiny/test"
    )
    assert wrapped.name == "clip:tiny/test"
    v = views(6)
    np.testing.assert_array_equal(wrapped.score(v, PHRASES), scorer.score(v, PHRASES))


def test_missing_checkpoint_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "clip.pt"
    with pytest.raises(ClipWeightsError) as info:
        ClipScorer.load(ClipConfig(model_name=TINY, pretrained=str(missing)))
    message = str(info.value)
    assert message.startswith(f"CLIP checkpoint file '{missing}' does not exist.")
    for how in ("Hugging Face hub", "HF_HOME", "--clip-pretrained PATH"):
        assert how in message


def test_corrupt_or_mismatched_checkpoint_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ClipWeightsError) as info:
        ClipScorer.load(ClipConfig(model_name=TINY, pretrained=str(bad)))
    message = str(info.value)
    assert message.startswith(f"{bad} is not an open_clip checkpoint: ")
    assert "\n" not in message and "--clip-pretrained PATH" in message
    assert "weights_only" not in message  # torch's advice to load unsafely is not passed on
    other = tmp_path / "vit.pt"  # a real state dict of another architecture
    torch.save({"logit_scale": torch.zeros(())}, other)
    with pytest.raises(ClipWeightsError, match=f"CLIP checkpoint {other} could not be loaded"):
        ClipScorer.load(ClipConfig(model_name=TINY, pretrained=str(other)))


def test_unknown_tag_lists_the_valid_ones() -> None:
    with pytest.raises(ClipWeightsError) as info:
        ClipScorer.load(ClipConfig(model_name="ViT-B-32", pretrained="no_such_tag"))
    message = str(info.value)
    assert "'no_such_tag' is neither a checkpoint file nor a pretrained tag of ViT-B-32" in message
    assert "laion2b_s34b_b79k" in message and "--clip-pretrained PATH" in message


def test_known_tag_without_network_or_cache(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The cache (here ``cache_dir``) is read first; offline, a miss fails at once (the
    message in full: tests/test_clip_weights.py)."""
    import huggingface_hub.constants

    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    start = time.perf_counter()
    with pytest.raises(ClipWeightsError) as info:
        ClipScorer.load(
            ClipConfig(
                model_name="ViT-B-32", pretrained="laion2b_s34b_b79k", cache_dir=str(tmp_path)
            )
        )
    assert time.perf_counter() - start < 5
    message = str(info.value)
    assert message.startswith(
        "CLIP weights ViT-B-32/laion2b_s34b_b79k are not cached and cannot be downloaded "
        "(HF_HUB_OFFLINE is set)"
    )
    for how in (f"in {tmp_path}.", "--scorer semantic", "--clip-pretrained PATH", "HF_HOME"):
        assert how in message
    assert "\n" not in message


def test_unknown_model_name_lists_valid_ones() -> None:
    with pytest.raises(ClipModelError) as info:
        ClipScorer.load(ClipConfig(model_name="ViT-B-33", pretrained=None))
    message = str(info.value)
    assert message.startswith("unknown open_clip model 'ViT-B-33'. Did you mean ViT-B-32")
    assert "Available models: " in message and "RN50" in message and TINY in message


def test_bad_inputs(scorer: ClipScorer) -> None:
    with pytest.raises(ScorerError, match="must be uint8"):
        scorer.score(Views(rgb=np.zeros((4, 64, 64, 3), np.float32)), PHRASES)
    with pytest.raises(ScorerError, match=r"must be \(n_views, H, W, 3\)"):
        scorer.score(Views(rgb=np.zeros((64, 64, 3), np.uint8)), PHRASES)
    with pytest.raises(ScorerError, match="no phrases"):
        scorer.score(views(), [])
    with pytest.raises(ScorerError, match="not one str"):
        scorer.score(views(), "go to the kitchen")
    with pytest.raises(ConfigError, match="threads must be None or an int >= 1"):
        ClipConfig(threads=0)
    with pytest.raises(ConfigError, match="image_cache_size"):
        ClipConfig(image_cache_size=-1)
