"""Which CLIP to load: :class:`ClipConfig`, and resolving its model name and weights.

Model names (open_clip architectures, model-config JSON files, ``hf-hub:`` / ``local-dir:``)
and weights (pretrained tags, local checkpoint files) are checked here before anything is
loaded; a checkpoint file is read safely, never run. :mod:`navigator.scorers.clip` loads
the model with them.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

import open_clip
import torch
from clipnav.navigator.scorers.base import ScorerError
from clipnav.navigator.scorers.clip_weights import DEFAULT_MODEL, DEFAULT_PRETRAINED
from clipnav.navigator.scorers.clip_weights import ClipWeightsError as ClipWeightsError
from clipnav.navigator.scorers.precision import PRECISIONS, Precision
from clipnav.navigator.scorers.run_dir import check_model_config
from clipnav.navigator.scorers.weights import CHECKPOINT_SUFFIXES as CHECKPOINT_SUFFIXES
from clipnav.navigator.scorers.weights import is_local_weights
from clipnav.sim.errors import ConfigError
from clipnav.sim.schema import read_json

DEFAULT_NEUTRAL_PROMPTS: tuple[str, ...] = (
    "a photo of a room",
    "a photo of a wall",
    "a photo of a floor",
)
_SCHEMAS = ("hf-hub:", "local-dir:")
WEIGHTS_HOW_TO = (
    "Provide CLIP weights in one of three ways: (1) network access to the Hugging Face hub, "
    "so open_clip downloads and caches them on first use; (2) a Hugging Face cache that "
    "holds them (HF_HOME points at it; with HF_HUB_OFFLINE=1 the network is never tried); "
    "(3) a local checkpoint file, passed with --clip-pretrained PATH. Or run with "
    "--scorer semantic, or train a grounder here (`clipnav grounding-train`) and pass its "
    "run directory with --clip-pretrained"
)


class ClipModelError(ScorerError):
    """The open_clip model name is unknown."""


@dataclass(frozen=True)
class ClipConfig:
    """Which CLIP to load and how to run it.

    model_name: an open_clip architecture (``open_clip.list_models()``), a path to an open_clip
    model-config JSON (a custom architecture, registered under the file stem), or an ``hf-hub:`` /
    ``local-dir:`` name. pretrained: a tag of that architecture
    (``open_clip.list_pretrained_tags_by_model``), a local checkpoint file, or None for
    random weights (benchmarks only). device: torch device, e.g. "cpu" or "cuda".
    threads: ``torch.set_num_threads`` at load (process-wide); None: at most
    :func:`~navigator.scorers.capability.auto_threads` (lowered to it, never raised).
    image_cache_size: image embeddings kept, least recently used dropped (0: no cache).
    cache_dir: download cache for tags (default: Hugging Face's, ``HF_HUB_CACHE`` / ``HF_HOME``; see
    :mod:`navigator.scorers.clip_weights`). precision: one of
    ``PRECISIONS`` (see :mod:`navigator.scorers.precision`; ``auto`` is resolved at load,
    and the scorer's ``precision`` says what runs).
    """

    model_name: str = DEFAULT_MODEL
    pretrained: str | None = DEFAULT_PRETRAINED
    device: str = "cpu"
    threads: int | None = None
    image_cache_size: int = 256
    cache_dir: str | None = None
    neutral_prompts: tuple[str, ...] = DEFAULT_NEUTRAL_PROMPTS
    precision: Precision = "auto"

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ConfigError(
                f"unknown CLIP precision {self.precision!r}; choose from {PRECISIONS}"
            )
        if self.threads is not None and (not isinstance(self.threads, int) or self.threads < 1):
            raise ConfigError(f"threads must be None or an int >= 1, got {self.threads!r}")
        if not isinstance(self.image_cache_size, int) or self.image_cache_size < 0:
            raise ConfigError(
                f"image_cache_size must be an int >= 0, got {self.image_cache_size!r}"
            )
        if not self.neutral_prompts or not all(p.strip() for p in self.neutral_prompts):
            raise ConfigError("neutral_prompts must be one or more non-empty prompts")
        try:
            torch.device(self.device)
        except RuntimeError as exc:
            raise ConfigError(f"device {self.device!r} is not a torch device: {exc}") from None

    @property
    def pretrained_is_path(self) -> bool:
        """Whether ``pretrained`` names a file or directory rather than a tag
        (:func:`~.weights.weights_kind`)."""
        return is_local_weights(self.pretrained)


def register_config_file(model_name: str) -> str:
    """A model name that is a path to an open_clip model-config JSON is registered under
    the file's stem (a custom architecture); any other name is returned unchanged."""
    path = Path(model_name)
    if path.suffix != ".json":
        return model_name
    if not path.is_file():
        raise ClipModelError(f"model config file {model_name} does not exist")
    check_model_config(read_json(path, ClipModelError, "model config"), path)
    open_clip.add_model_config(path)
    return path.stem


def check_model_name(model_name: str) -> None:
    if model_name.startswith(_SCHEMAS):
        return
    models = open_clip.list_models()
    if model_name.replace("/", "-") not in models:
        close = difflib.get_close_matches(model_name, models, n=3)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise ClipModelError(
            f"unknown open_clip model {model_name!r}.{hint} Available models: {', '.join(models)}"
        )


def resolve_pretrained(config: ClipConfig) -> tuple[str | None, str]:
    """(value for open_clip's ``pretrained``, short label for the scorer's name)."""
    p = config.pretrained
    if config.model_name.startswith(_SCHEMAS):  # weights come with the model; open_clip
        return None, "hub"  # ignores `pretrained` then
    if p is None:
        return None, "random"
    if config.pretrained_is_path:
        path = Path(p).expanduser()
        if path.is_dir():
            raise ClipWeightsError(
                f"{str(path)!r} is a directory, not a CLIP checkpoint file; a grounder run "
                "directory loads through the navigator factory (--clip-pretrained RUN) or "
                "navigator.scorers.learned.load_run_scorer"
            )
        if not path.is_file():
            raise ClipWeightsError(
                f"CLIP checkpoint file {str(path)!r} does not exist. {WEIGHTS_HOW_TO}"
            )
        return str(path), path.name
    name = config.model_name.replace("/", "-")
    if not open_clip.get_pretrained_cfg(name, p):
        tags = open_clip.list_pretrained_tags_by_model(name)
        raise ClipWeightsError(
            f"{p!r} is neither a checkpoint file nor a pretrained tag of {config.model_name}; "
            f"its tags: {tags or 'none'}. {WEIGHTS_HOW_TO}"
        )
    return p, p


def check_checkpoint_file(path: str) -> None:
    """ClipWeightsError unless ``path`` is a file of tensors (read safely; it is not loaded
    into a model, so a checkpoint of another architecture passes)."""
    if not Path(path).expanduser().is_file():
        raise ClipWeightsError(f"CLIP checkpoint file {path!r} does not exist. {WEIGHTS_HOW_TO}")
    if not_a_checkpoint(str(Path(path).expanduser())):
        raise ClipWeightsError(NOT_A_CHECKPOINT.format(path=path))


NOT_A_CHECKPOINT = (
    "{path} is not an open_clip checkpoint: torch cannot read it as a file of tensors (it "
    "was refused without running anything in it). Give the checkpoint of an open_clip model "
    "(.pt, .bin or .safetensors) with --clip-pretrained PATH"
)


def not_a_checkpoint(path: str) -> bool:
    """Whether ``path`` cannot be read as a file of tensors at all (rather than being a
    checkpoint that does not fit the architecture). Reads it safely: ``weights_only``
    for torch files, safetensors' own reader; nothing in the file is ever run."""
    try:
        if path.endswith(".safetensors"):
            from safetensors import safe_open

            with safe_open(path, framework="pt") as f:
                f.keys()
        else:
            torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - unreadable in any way: not a checkpoint
        return True
    return False
