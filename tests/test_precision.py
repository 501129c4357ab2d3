"""CLIP inference precision: resolution through the capability probe, and what each
precision does to the tiny model's scores (navigator/scorers/precision.py)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import open_clip
import pytest
import torch
from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
from clipnav.navigator.scorers.precision import (
    PRECISIONS,
    CpuCapabilities,
    InferencePrecision,
    precision_choice,
    probe_cpu,
    resolve_precision,
)
from clipnav.sim.errors import ConfigError
from clipnav.sim.types import Views

from tests.tiny_clip import TINY_CLIP_CONFIG

TINY = "clipnav-tiny-precision"
PHRASES = ["go to the kitchen", "enter the second bedroom", "a blue towel", "the sofa"]
BF16_CPU = CpuCapabilities(native_bf16_matmul=True, int8_quantized_linear=True)
PLAIN_CPU = CpuCapabilities(native_bf16_matmul=False, int8_quantized_linear=True)
NO_INT8_CPU = CpuCapabilities(native_bf16_matmul=False, int8_quantized_linear=False)


@pytest.fixture(scope="module", autouse=True)
def tiny_model_config() -> Iterator[None]:
    torch.set_num_threads(1)
    open_clip.factory._MODEL_CONFIGS[TINY] = TINY_CLIP_CONFIG
    yield
    del open_clip.factory._MODEL_CONFIGS[TINY]


def tiny_model() -> torch.nn.Module:
    torch.manual_seed(0)
    return open_clip.create_model(TINY)


def scorer(precision: str) -> ClipScorer:
    return ClipScorer.from_model(
        tiny_model(), None, open_clip.get_tokenizer(TINY), "tiny", precision=precision
    )


def views(seed: int, n: int = 4) -> Views:
    rng = np.random.default_rng(seed)
    return Views(rgb=rng.integers(0, 256, (n, 64, 64, 3), dtype=np.uint8))


def never_asked() -> CpuCapabilities:
    raise AssertionError("the CPU probe must not be asked")


# -- resolution ---------------------------------------------------------------------------
def test_auto_on_a_cpu_without_native_bf16_is_fp32() -> None:
    assert resolve_precision("auto", "cpu", lambda: PLAIN_CPU) == "fp32"


def test_auto_on_a_cpu_with_native_bf16_is_bf16() -> None:
    assert resolve_precision("auto", "cpu", lambda: BF16_CPU) == "bf16"


def test_explicit_precisions_are_kept_and_fp32_asks_nothing() -> None:
    assert resolve_precision("fp32", "cpu", never_asked) == "fp32"
    assert resolve_precision("bf16", "cpu", lambda: PLAIN_CPU) == "bf16"  # emulated, as asked
    assert resolve_precision("int8", "cpu", lambda: PLAIN_CPU) == "int8"


def test_unknown_precision_names_the_choices() -> None:
    with pytest.raises(ConfigError) as err:
        resolve_precision("fp16", "cpu", never_asked)
    assert str(err.value) == (
        "unknown CLIP precision 'fp16'; choose from ('auto', 'fp32', 'bf16', 'int8')"
    )
    with pytest.raises(ConfigError, match="unknown CLIP precision 'half'"):
        ClipConfig(precision="half")


def test_int8_needs_a_quantised_engine() -> None:
    with pytest.raises(ConfigError, match="'int8' needs a quantised engine"):
        resolve_precision("int8", "cpu", lambda: NO_INT8_CPU)


def test_int8_is_refused_on_a_gpu_and_the_probe_is_not_asked() -> None:
    with pytest.raises(ConfigError) as err:
        resolve_precision("int8", "cuda", never_asked)
    assert "runs on the CPU only; device is cuda" in str(err.value)


@pytest.mark.parametrize(("supported", "want"), [(True, "bf16"), (False, "fp32")])
def test_auto_on_a_gpu_follows_its_bf16_support(
    monkeypatch: pytest.MonkeyPatch, supported: bool, want: str
) -> None:
    """The CUDA path, on a CPU: the CUDA probe is replaced."""
    from clipnav.navigator.scorers import capability

    asked: list[str] = []
    monkeypatch.setattr(capability, "cuda_bf16", lambda d: asked.append(d) or supported)
    assert resolve_precision("auto", "cuda:0", never_asked) == want
    assert asked == ["cuda:0"]
    choice = precision_choice("auto", "cuda:0", never_asked)
    assert choice.reason == (
        "auto: cuda:0 supports bf16 (autocast)"
        if supported
        else "auto: cuda:0 does not support bf16"
    )
    assert precision_choice("bf16", "cuda", never_asked).reason == "asked for"


def test_bf16_on_a_gpu_is_autocast_over_the_fp32_model() -> None:
    gpu = InferencePrecision("bf16", "cuda")
    assert gpu.input_dtype == torch.float32  # autocast casts inside, the input stays fp32
    model = tiny_model()
    assert gpu.prepare(model) is model
    assert InferencePrecision("bf16", "cpu").input_dtype == torch.bfloat16


def test_other_devices_run_fp32_only() -> None:
    assert resolve_precision("auto", "meta", never_asked) == "fp32"
    with pytest.raises(ConfigError, match="supported on 'cpu' and 'cuda' devices; device is meta"):
        resolve_precision("bf16", "meta", never_asked)


def test_the_probe_reads_torch() -> None:
    caps = probe_cpu()
    native = torch.cpu.get_capabilities()
    want = bool(native.get("amx_bf16") or native.get("avx512_bf16"))
    assert caps.native_bf16_matmul == (want and torch.ops.mkldnn._is_mkldnn_bf16_supported())
    assert set(caps.features) <= {"amx_bf16", "avx512_bf16"}
    assert bool(caps.features) == want


def test_the_scorer_resolves_auto_through_its_probe() -> None:
    model, tok = tiny_model(), open_clip.get_tokenizer(TINY)
    plain = ClipScorer.from_model(model, None, tok, "t", precision="auto", probe=lambda: PLAIN_CPU)
    assert plain.precision == "fp32"
    fast = ClipScorer.from_model(model, None, tok, "t", precision="auto", probe=lambda: BF16_CPU)
    assert fast.precision == "bf16"
    assert next(fast.model.parameters()).dtype == torch.bfloat16
    assert next(plain.model.parameters()).dtype == torch.float32  # the copy left it alone


def test_inference_precision_takes_resolved_names_only() -> None:
    with pytest.raises(ConfigError, match="resolve 'auto' with resolve_precision first"):
        InferencePrecision("auto")
    assert PRECISIONS[1:] == ("fp32", "bf16", "int8")


# -- what each precision does to scores -------------------------------------------------
def test_fp32_scores_are_unchanged_by_the_precision_layer() -> None:
    """fp32 through InferencePrecision gives the bits of a bare encode_image call."""
    s = scorer("fp32")
    v = views(3)
    emb = s.image_embeddings(v.rgb)
    with torch.inference_mode():
        bare = s.model.encode_image(s.preprocess(v.rgb), normalize=True).numpy()
    np.testing.assert_array_equal(emb, bare)


# Measured on the tiny model (32-d embeddings, so coarser than ViT-B-32's 512): largest
# score difference 0.0066 (bf16) / 0.020 (int8, whose text tower is quantised too), image
# cosine >= 0.99997, text cosine >= 0.9999 / 0.9989.
@pytest.mark.parametrize(
    ("precision", "tol", "text_cos"), [("bf16", 0.01, 0.9995), ("int8", 0.03, 0.998)]
)
def test_reduced_precision_scores_are_close_to_fp32(
    precision: str, tol: float, text_cos: float
) -> None:
    ref, low = scorer("fp32"), scorer(precision)
    cos_t = np.sum(ref.text_embeddings(PHRASES) * low.text_embeddings(PHRASES), axis=1)
    assert np.all(cos_t > text_cos), cos_t
    assert low.precision == precision
    for seed in range(3):
        v = views(seed)
        a, b = ref.score(v, PHRASES), low.score(v, PHRASES)
        assert b.shape == a.shape and b.dtype == np.float64
        np.testing.assert_allclose(b, a, atol=tol)
        emb_a, emb_b = ref.image_embeddings(v.rgb), low.image_embeddings(v.rgb)
        assert emb_b.dtype == np.float32
        np.testing.assert_allclose(np.linalg.norm(emb_b, axis=1), 1.0, atol=1e-5)
        cos = np.sum(emb_a * emb_b, axis=1)
        assert np.all(cos > 0.9995), cos


def test_reduced_precision_really_changes_the_computation() -> None:
    """The tolerance test above cannot pass by running fp32 under another name."""
    v = views(0)
    fp32 = scorer("fp32").image_embeddings(v.rgb)
    for precision in ("bf16", "int8"):
        assert not np.array_equal(scorer(precision).image_embeddings(v.rgb), fp32)


def test_int8_quantises_the_linear_layers() -> None:
    s = scorer("int8")
    kinds = {type(m).__module__ for m in s.model.modules()}
    assert any("quantized" in k for k in kinds), kinds


def test_reduced_precision_scores_are_deterministic() -> None:
    v = views(5)
    for precision in ("bf16", "int8"):
        np.testing.assert_array_equal(
            scorer(precision).score(v, PHRASES), scorer(precision).score(v, PHRASES)
        )


# -- the navigator spec -------------------------------------------------------------------
def test_the_spec_records_the_resolved_precision(monkeypatch: pytest.MonkeyPatch) -> None:
    from clipnav.navigator.scorers import capability
    from clipnav.navigator.spec import NavigatorSpec

    monkeypatch.setattr(capability, "probe_cpu", lambda: BF16_CPU)
    auto = NavigatorSpec(scorer="clip")
    assert auto.clip_precision == "auto"
    assert auto.resolved().clip_precision == "bf16"
    assert auto.to_json()["clip_precision"] == "bf16"  # what ran, not "auto"
    explicit = NavigatorSpec(scorer="clip", clip_precision="int8")
    assert explicit.resolved() is explicit and explicit.to_json()["clip_precision"] == "int8"
    oracle = NavigatorSpec(scorer="semantic")
    assert oracle.resolved() is oracle and "clip_precision" not in oracle.to_json()


def test_training_autocast_keeps_fp32_weights_and_computes_in_bf16() -> None:
    from clipnav.navigator.scorers.precision import training_autocast

    layer = torch.nn.Linear(8, 4)
    x = torch.randn(2, 8)
    with training_autocast("bf16"):
        y = layer(x)
    assert y.dtype == torch.bfloat16 and layer.weight.dtype == torch.float32
    y.float().sum().backward()
    assert layer.weight.grad is not None and layer.weight.grad.dtype == torch.float32
    with training_autocast("fp32"):
        assert layer(x).dtype == torch.float32
    with pytest.raises(ConfigError, match="'int8' is for inference only"):
        training_autocast("int8")
