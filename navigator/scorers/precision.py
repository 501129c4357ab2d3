"""Numeric precision of CLIP inference: what the hardware offers, what ``auto`` picks, and
how a model is run at the chosen precision.

Precisions (``ClipConfig.precision``):

- ``fp32``: the model as trained, float32 throughout.
- ``bf16``: on a CPU the weights and the input are cast to bfloat16 (oneDNN runs the
  matmuls natively on AMX / AVX-512-BF16; elsewhere it emulates them, slowly); on a GPU the
  fp32 model runs under ``torch.autocast("cuda", dtype=torch.bfloat16)``. Casting the CPU
  model measured faster than CPU autocast (which re-casts every weight on every forward).
- ``int8``: dynamic quantisation of the ``nn.Linear`` layers (int8 weights, activations
  quantised per batch), CPU only. The attention projections inside ``nn.MultiheadAttention``
  stay float32 (torch does not quantise them dynamically).
- ``auto``: ``bf16`` on a CUDA device that supports it, ``bf16`` on a CPU with native bf16
  matmul, else ``fp32``.

Embeddings are normalised in float32 whatever the precision, and scores are computed from
them in float64 (:mod:`navigator.scorers.clip`): a precision changes the embeddings only.

The CPU capability is asked of torch in one place, :func:`probe_cpu`; everything else
takes a :class:`CpuCapabilities` (or a function returning one), so tests inject a CPU.
"""

from __future__ import annotations

import contextlib
import copy
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, get_args

from clipnav.sim.errors import ConfigError

if TYPE_CHECKING:  # torch loads on first use: navigator.spec imports the names above
    import torch

Precision = Literal["auto", "fp32", "bf16", "int8"]
PRECISIONS: tuple[str, ...] = get_args(Precision)
"""Values of ``ClipConfig.precision``; every one but ``auto`` is a resolved precision."""
RESOLVED = ("fp32", "bf16", "int8")


@dataclass(frozen=True)
class CpuCapabilities:
    """What the CPU offers CLIP inference.

    native_bf16_matmul: oneDNN can run bf16 matmuls in hardware (AMX-BF16 or AVX-512-BF16),
    not by emulation. int8_quantized_linear: torch has a quantised-linear engine here
    (fbgemm / onednn / x86). features: the instruction-set names that decided it (reports).
    """

    native_bf16_matmul: bool
    int8_quantized_linear: bool
    features: tuple[str, ...] = ()


def probe_cpu() -> CpuCapabilities:
    """Ask torch / oneDNN what this CPU offers (cheap; call it once and pass it on).

    bf16 is native when oneDNN is built in and reports bf16 support, and the CPU has
    AMX-BF16 or AVX-512-BF16 (``torch.cpu.get_capabilities``): oneDNN's own check also
    accepts plain AVX-512, where it emulates bf16 at no gain.
    """
    import torch

    caps: Mapping[str, Any] = torch.cpu.get_capabilities()
    features = tuple(f for f in ("amx_bf16", "avx512_bf16") if caps.get(f))
    onednn_bf16 = bool(
        torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported()
    )
    engines = set(torch.backends.quantized.supported_engines) - {"none"}
    return CpuCapabilities(
        native_bf16_matmul=onednn_bf16 and bool(features),
        int8_quantized_linear=bool(engines),
        features=features,
    )


def _check_name(precision: str) -> None:
    if precision not in PRECISIONS:
        raise ConfigError(f"unknown CLIP precision {precision!r}; choose from {PRECISIONS}")


def resolve_precision(
    precision: str,
    device: str | torch.device = "cpu",
    probe: Callable[[], CpuCapabilities] = probe_cpu,
) -> str:
    """The precision that runs: ``auto`` decided for ``device`` (see the module docstring),
    any other value checked to be possible there. ``probe`` is asked only on a CPU.

    Raises :class:`ConfigError` for an unknown name, ``int8`` on a GPU, or ``int8`` on a
    CPU build of torch without a quantised engine.
    """
    import torch

    _check_name(precision)
    dev = torch.device(device)
    if dev.type == "cuda":
        if precision == "int8":
            raise ConfigError(
                "CLIP precision 'int8' (dynamic quantisation) runs on the CPU only; "
                f"device is {dev}; choose from ('auto', 'fp32', 'bf16') on a GPU"
            )
        if precision == "auto":
            return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
        return precision
    if dev.type != "cpu":
        if precision in ("auto", "fp32"):
            return "fp32"
        raise ConfigError(
            f"CLIP precision {precision!r} is supported on 'cpu' and 'cuda' devices; "
            f"device is {dev}; use 'fp32' (or 'auto') there"
        )
    if precision == "fp32":
        return "fp32"
    caps = probe()
    if precision == "auto":
        return "bf16" if caps.native_bf16_matmul else "fp32"
    if precision == "int8" and not caps.int8_quantized_linear:
        raise ConfigError(
            "CLIP precision 'int8' needs a quantised engine in torch "
            f"(torch.backends.quantized.supported_engines = "
            f"{torch.backends.quantized.supported_engines}); choose 'fp32' or 'bf16'"
        )
    return precision


class InferencePrecision:
    """One resolved precision on one device: converts a model and runs its towers.

    ``prepare`` returns the model to run (a converted copy for ``bf16`` / ``int8`` on a
    CPU; the model itself otherwise); ``encode_image`` / ``encode_text`` call its towers
    under the right input dtype and autocast, in inference mode, and return float32.
    """

    def __init__(self, precision: str, device: str | torch.device = "cpu") -> None:
        if precision not in RESOLVED:
            raise ConfigError(
                f"InferencePrecision takes a resolved precision {RESOLVED}, got {precision!r}; "
                "resolve 'auto' with resolve_precision first"
            )
        import torch

        self.precision = precision
        self.device = torch.device(device)
        self._autocast = precision == "bf16" and self.device.type == "cuda"
        self.input_dtype = (
            torch.bfloat16 if precision == "bf16" and not self._autocast else torch.float32
        )

    def __repr__(self) -> str:
        return f"InferencePrecision({self.precision!r}, {str(self.device)!r})"

    def prepare(self, model: torch.nn.Module) -> torch.nn.Module:
        """The model to run at this precision, in eval mode (``model`` is not modified
        for ``bf16`` / ``int8`` on a CPU: those get a converted copy)."""
        import torch

        model = model.eval()
        if self.precision == "int8":
            return _quantize_linear(model)
        if self.input_dtype == torch.bfloat16:
            return copy.deepcopy(model).to(torch.bfloat16)
        return model

    @contextlib.contextmanager
    def running(self) -> Iterator[None]:
        """Inference mode, plus CUDA autocast for ``bf16`` on a GPU."""
        import torch

        with torch.inference_mode():
            if self._autocast:
                with torch.autocast("cuda", dtype=torch.bfloat16):
                    yield
            else:
                yield

    def encode_image(self, model: Any, batch: torch.Tensor) -> torch.Tensor:
        """[N, 3, h, w] float32 normalised input -> [N, D] float32 unit embeddings."""
        with self.running():
            emb = model.encode_image(batch.to(self.input_dtype))
            return _unit(emb)  # in float32: unit to float32 precision

    def encode_text(self, model: Any, tokens: torch.Tensor) -> torch.Tensor:
        """[n, context_length] int64 tokens -> [n, D] float32 unit embeddings."""
        with self.running():
            return _unit(model.encode_text(tokens))


def training_autocast(precision: str, device: str | torch.device = "cpu") -> Any:
    """The context to run a training step's forward pass in: ``torch.autocast`` to
    bfloat16 on the device for ``bf16`` (the weights and the optimizer stay float32, as
    training needs), a no-op for ``fp32``. ``auto`` is resolved first (with
    :func:`probe_cpu` on a CPU); ``int8`` does not train and is refused."""
    import torch

    resolved = resolve_precision(precision, device)
    if resolved == "int8":
        raise ConfigError("precision 'int8' is for inference only; train at 'fp32' or 'bf16'")
    if resolved == "fp32":
        return contextlib.nullcontext()
    return torch.autocast(torch.device(device).type, dtype=torch.bfloat16)


def _unit(emb: torch.Tensor) -> torch.Tensor:
    """[n, D] -> [n, D] float32, normalised in float32 (open_clip's ``normalize=True``)."""
    import torch.nn.functional as F

    return F.normalize(emb.float(), dim=-1)


def _quantize_linear(model: torch.nn.Module) -> torch.nn.Module:
    """A copy of ``model`` with every ``nn.Linear`` dynamically quantised to int8."""
    import torch

    with warnings.catch_warnings():  # torch's deprecation notices for torch.ao, per load
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", message=r".*(torch\.ao\.quantization|quantize_per).*")
        out = torch.ao.quantization.quantize_dynamic(
            model, {torch.nn.Linear}, dtype=torch.qint8, inplace=False
        )
    for m in out.modules():
        if isinstance(m, torch.ao.nn.quantized.dynamic.Linear):
            # open_clip asks a block's MLP for its weight dtype to cast the text input;
            # a quantised layer's ``weight`` is a method, so it reads this attribute instead
            setattr(m, "int8_original_dtype", torch.float32)  # noqa: B010 - not a Module attr
    return out
