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
- ``auto``: decided by :func:`navigator.scorers.capability.auto_inference_precision`:
  ``bf16`` on a CUDA device that supports it and on a CPU with native bf16 matmul, else
  ``fp32`` (``int8`` only once :func:`~navigator.scorers.capability.int8_is_auto` allows).

Embeddings are normalised in float32 whatever the precision, and scores are computed from
them in float64 (:mod:`navigator.scorers.clip`): a precision changes the embeddings only.

The machine is asked in one place, :mod:`navigator.scorers.capability` (its probes are
re-exported here); every function takes a probe (a function returning a
:class:`CpuCapabilities`), so tests inject a CPU.
"""

from __future__ import annotations

import contextlib
import copy
import warnings
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Literal, get_args

from clipnav.navigator.scorers import capability
from clipnav.navigator.scorers.capability import CpuCapabilities as CpuCapabilities
from clipnav.navigator.scorers.capability import PrecisionChoice
from clipnav.navigator.scorers.capability import probe_cpu as probe_cpu
from clipnav.sim.errors import ConfigError

if TYPE_CHECKING:  # torch loads on first use: navigator.spec imports the names above
    import torch

Precision = Literal["auto", "fp32", "bf16", "int8"]
PRECISIONS: tuple[str, ...] = get_args(Precision)
"""Values of ``ClipConfig.precision``; every one but ``auto`` is a resolved precision."""
RESOLVED = ("fp32", "bf16", "int8")
TrainPrecision = Literal["auto", "bf16", "fp32"]
TRAIN_PRECISIONS: tuple[str, ...] = get_args(TrainPrecision)
"""Precisions a grounder trains at (``auto``: :func:`training_precision`)."""
Probe = Callable[[], CpuCapabilities]


def _check_name(precision: str) -> None:
    if precision not in PRECISIONS:
        raise ConfigError(f"unknown CLIP precision {precision!r}; choose from {PRECISIONS}")


def _cpu(probe: Probe | None) -> CpuCapabilities:
    return probe() if probe is not None else capability.probe_cpu()


def precision_choice(
    precision: str, device: str | torch.device = "cpu", probe: Probe | None = None
) -> PrecisionChoice:
    """The precision that runs and why: ``auto`` decided for ``device``
    (:func:`~navigator.scorers.capability.auto_inference_precision`), any other value
    checked to be possible there. ``probe`` (default: the capability probe) is asked only
    on a CPU, and not for ``fp32``.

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
            return capability.auto_inference_precision(str(dev))
        return PrecisionChoice(precision, "asked for")
    if dev.type != "cpu":
        if precision in ("auto", "fp32"):
            return PrecisionChoice("fp32", f"fp32 is the only precision on {dev}")
        raise ConfigError(
            f"CLIP precision {precision!r} is supported on 'cpu' and 'cuda' devices; "
            f"device is {dev}; use 'fp32' (or 'auto') there"
        )
    if precision == "fp32":
        return PrecisionChoice("fp32", "asked for")
    caps = _cpu(probe)
    if precision == "auto":
        return capability.auto_inference_precision("cpu", caps)
    if precision == "int8" and not caps.int8_quantized_linear:
        raise ConfigError(
            "CLIP precision 'int8' needs a quantised engine in torch "
            f"(torch.backends.quantized.supported_engines = "
            f"{torch.backends.quantized.supported_engines}); choose 'fp32' or 'bf16'"
        )
    if precision == "bf16" and not caps.native_bf16_matmul:
        return PrecisionChoice("bf16", f"asked for; {capability.EMULATED}")
    return PrecisionChoice(precision, "asked for")


def resolve_precision(
    precision: str, device: str | torch.device = "cpu", probe: Probe | None = None
) -> str:
    """The precision that runs (:func:`precision_choice` without its reason)."""
    return precision_choice(precision, device, probe).precision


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


def training_precision(
    precision: str, device: str | torch.device = "cpu", probe: Probe | None = None
) -> PrecisionChoice:
    """The precision a training step runs at and why: ``auto`` is bf16 only where it is
    native (:func:`~navigator.scorers.capability.auto_training_precision`), else fp32;
    ``bf16`` and ``fp32`` as asked. ``int8`` does not train and is refused."""
    import torch

    if precision == "int8":
        raise ConfigError(
            f"precision 'int8' is for inference only; train at one of {TRAIN_PRECISIONS}"
        )
    if precision not in TRAIN_PRECISIONS:
        raise ConfigError(
            f"training precision must be one of {TRAIN_PRECISIONS}, got {precision!r}"
        )
    dev = torch.device(device)
    if precision == "auto":
        cpu = _cpu(probe) if dev.type == "cpu" else None
        return capability.auto_training_precision(str(dev), cpu)
    return precision_choice(precision, dev, probe)


def training_autocast(precision: str, device: str | torch.device = "cpu") -> Any:
    """The context to run a training step's forward pass in: ``torch.autocast`` to
    bfloat16 on the device for ``bf16`` (the weights and the optimizer stay float32, as
    training needs), a no-op for ``fp32``. ``auto`` is resolved first
    (:func:`training_precision`); ``int8`` does not train and is refused."""
    import torch

    resolved = training_precision(precision, device).precision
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
