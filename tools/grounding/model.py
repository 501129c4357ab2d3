"""The grounder's architecture: a small open_clip config sized for 2 CPU cores, or any
open_clip model (by name or model-config JSON) to fine-tune real CLIP weights."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import open_clip
import torch
from clipnav.navigator.scorers.clip_weights import weights_access
from clipnav.navigator.scorers.run_dir import check_model_config
from clipnav.sim.errors import ConfigError
from clipnav.sim.schema import read_json
from clipnav.tools.grounding.config import DEFAULT_MODEL

DEFAULT_CONFIG: dict[str, Any] = {
    "embed_dim": 128,
    "vision_cfg": {"image_size": 64, "layers": 4, "width": 128, "patch_size": 16, "head_width": 32},
    "text_cfg": {"context_length": 16, "vocab_size": 49408, "width": 128, "heads": 4, "layers": 4},
}
"""ViT 64 px, patch 16, width 128, 4 layers; text width 128, 4 layers, context 16 (8.0M
parameters, most in the token embedding): a training step of 128 pairs costs a third of
patch 8 / context 32 (measured here: 2.4 s vs 7.3 s on one loaded core), so it sees three
times the samples in the same minutes. Captions and keyphrases fit 16 tokens."""


def model_config(model: str) -> tuple[str, dict[str, Any]]:
    """(name, open_clip model config) of ``model``: the default name, an open_clip
    architecture, or a path to a model-config JSON (named by its file stem)."""
    if model == DEFAULT_MODEL:
        return DEFAULT_MODEL, json.loads(json.dumps(DEFAULT_CONFIG))
    path = Path(model)
    if path.suffix == ".json":
        if not path.is_file():
            raise ConfigError(f"model config file {model} does not exist")
        return path.stem, check_model_config(read_json(path, ConfigError, "model config"), path)
    cfg = open_clip.get_model_config(model)
    if cfg is None:
        raise ConfigError(
            f"unknown model {model!r}: give {DEFAULT_MODEL!r}, a model-config JSON or one of "
            f"open_clip.list_models() ({len(open_clip.list_models())} names, e.g. ViT-B-32)"
        )
    return model, cfg


def build_model(config_file: Path, arch: str, init: str | None) -> torch.nn.Module:
    """The open_clip model of a model-config JSON (registered under its file stem; the
    newest registration of a stem wins). ``init``: None (random weights), a checkpoint
    file, or a pretrained tag of the open_clip architecture ``arch``."""
    open_clip.add_model_config(config_file)
    try:
        if init is not None and not Path(init).is_file():
            with weights_access(arch, init):  # cached, or downloadable, or one-line error
                return open_clip.create_model(arch, pretrained=init)
        return open_clip.create_model(config_file.stem, pretrained=init)
    except (RuntimeError, ValueError, OSError) as exc:
        raise ConfigError(
            f"could not start {config_file} from {init!r}: {str(exc).strip()[:300]}"
        ) from None


def image_size(config: dict[str, Any]) -> int:
    size = config["vision_cfg"]["image_size"]
    return int(size if isinstance(size, int) else size[0])


def trims_text(model: Any) -> bool:
    """True when :func:`text_features` may cut the context of ``model``'s text tower:
    open_clip's CLIP text transformer with a causal mask and argmax (end-token) pooling."""
    return (
        isinstance(model, open_clip.CLIP)
        and getattr(model, "text_pool_type", None) == "argmax"
        and isinstance(getattr(model, "attn_mask", None), torch.Tensor)
    )


def text_features(model: Any, tokens: torch.Tensor) -> torch.Tensor:
    """``model.encode_text(tokens, normalize=True)`` ([U, n_ctx] int64 -> [U, D]), run
    over only the first L positions, L = the last end token's position + 1. The same
    numbers (to float rounding): with a causal mask a position sees only those before it,
    and pooling reads the end token (the highest token id), so the padding after it never
    reaches the output. Captions of 2-7 words fill about half of the grounder's 16 tokens.
    Models without that structure (:func:`trims_text`) run ``encode_text`` as it is."""
    if not trims_text(model):
        return model.encode_text(tokens, normalize=True)  # type: ignore[no-any-return]
    n = int(tokens.argmax(dim=-1).max()) + 1
    t = tokens[:, :n]
    cast = model.transformer.get_cast_dtype()
    x = model.token_embedding(t).to(cast) + model.positional_embedding[:n].to(cast)
    x = model.transformer(x, attn_mask=model.attn_mask[:n, :n])  # [U, n, width]
    x = model.ln_final(x)
    x = x[torch.arange(len(t)), t.argmax(dim=-1)]  # [U, width]: the end tokens
    proj = model.text_projection
    if proj is not None:
        x = proj(x) if isinstance(proj, torch.nn.Linear) else x @ proj
    return torch.nn.functional.normalize(x, dim=-1)
