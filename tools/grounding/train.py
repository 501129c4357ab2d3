"""Train an open_clip grounder on grounding data with CLIP's contrastive loss.

AdamW (no weight decay on gains, biases and the logit scale), linear warm-up then cosine
decay, driven by the step when training for ``steps`` (the default) or by elapsed
training time when for ``minutes`` (step-time estimates from the first steps are wrong
on a loaded machine). Each step's batch (:mod:`tools.grounding.batches`) is half whole
poses (the four views of a place: each other's hardest negatives) and half views drawn
uniformly; captions are re-drawn from the templates every step, and a caption that is
true of another view of the batch is no negative for it (:mod:`tools.grounding.loss`).
Images get colour-safe augmentation (:mod:`tools.grounding.augment`): brightness and
contrast, horizontal flips, with ``repaint`` > 0 (0.5 by default) walls, ceiling, doors
and door and window frames repainted in random colours of the table (data keeps each
pixel's surface class), which is true for every caption, and with ``recolour`` > 0 (off
by default) the colour channels of a view whose caption names no colour permuted.

Speed: background processes prepare the next batches while the model trains; the text
tower runs once per distinct caption of the batch (about half of them repeat) over the
tokens up to the last end token (about half of the context). Step ``k`` draws its batch
from ``PCG64([seed, k])``, so a run killed and resumed from its checkpoint continues
exactly as an uninterrupted one, with or without the background processes.

The run directory:

    RUN/model.json    open_clip model config (load with --clip-model RUN/model.json)
    RUN/model.pt      open_clip-loadable state dict (--clip-pretrained RUN/model.pt)
    RUN/state.pt      training state for resuming (model, optimiser, step, losses)
    RUN/card.json     data, steps, wall time, validation numbers
    RUN/loss.png      the loss curve
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import open_clip
import torch
from clipnav.navigator.scorers.precision import training_autocast
from clipnav.tools.grounding.augment import names_colour, permute_channels, recolour, repaint
from clipnav.tools.grounding.batches import Batch, Batcher, batch_stream
from clipnav.tools.grounding.config import TrainConfig, TrainError
from clipnav.tools.grounding.loss import clip_loss
from clipnav.tools.grounding.model import build_model, image_size, model_config, text_features
from clipnav.tools.grounding.shards import GroundingData, load_data
from tqdm import tqdm

RUN_FORMAT = "clipnav-grounder"
__all__ = [
    "Batcher",
    "TrainConfig",
    "TrainError",
    "lr_at",
    "make_optimizer",
    "names_colour",
    "permute_channels",
    "recolour",
    "repaint",
    "tokenizer_for",
    "train",
    "train_steps",
]


def lr_at(progress: float, config: TrainConfig) -> float:
    """Learning rate at ``progress`` in [0, 1]: linear warm-up to ``lr``, cosine to 0."""
    p = min(max(progress, 0.0), 1.0)
    if config.warmup > 0 and p < config.warmup:
        return config.lr * p / config.warmup
    q = (p - config.warmup) / (1.0 - config.warmup)
    return config.lr * 0.5 * (1.0 + math.cos(math.pi * q))


def _param_groups(model: torch.nn.Module, weight_decay: float) -> list[dict[str, Any]]:
    decay: list[torch.nn.Parameter] = []
    no_decay: list[torch.nn.Parameter] = []
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        exclude = p.ndim < 2 or "logit_scale" in name or "bn" in name or "ln" in name
        (no_decay if exclude else decay).append(p)
    return [
        {"params": no_decay, "weight_decay": 0.0},
        {"params": decay, "weight_decay": weight_decay},
    ]


def _atomic_save(obj: Any, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _math_attention() -> Any:
    """Attention through PyTorch's plain matmul-softmax kernel: at the grounder's 16-17
    tokens, the CPU flash kernel's backward took 55 % of a step (measured here: a
    128-pair step 0.40 s -> 0.21 s). A no-op where ``torch.nn.attention`` is missing."""
    try:
        from torch.nn.attention import SDPBackend, sdpa_kernel
    except ImportError:  # torch < 2.3
        return contextlib.nullcontext()
    return sdpa_kernel(SDPBackend.MATH)


def make_optimizer(model: torch.nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    """AdamW over :func:`_param_groups`; the fused kernel where torch has it for the
    model's device (CPU since torch 2.4; the optimiser step 48 -> 7 ms here)."""
    groups = _param_groups(model, config.weight_decay)
    try:
        return torch.optim.AdamW(groups, lr=config.lr, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.AdamW(groups, lr=config.lr)


def train_steps(
    model: Any,
    optimizer: torch.optim.Optimizer,
    batcher: Batcher,
    config: TrainConfig,
    state: dict[str, Any],
    tokenizer: Any,
    stop: int | None = None,
    progress: bool = False,
    on_checkpoint: Any = None,
    workers: int = 0,
) -> dict[str, Any]:
    """Run steps from ``state["step"]`` until the budget (or step ``stop``) is spent, the
    batches prepared by ``workers`` background processes (0: between the steps).

    state: step, elapsed (training seconds), losses [(step, loss)]; updated in place."""
    budget = None if config.minutes is None else config.minutes * 60.0
    total = config.steps
    end = min(s for s in (stop, total, 2**62) if s is not None)
    bar = tqdm(total=total, initial=state["step"], unit="step", disable=not progress)
    model.train()
    stream = batch_stream(batcher, config, tokenizer, state["step"], end, workers)
    while state["step"] < end and (budget is None or state["elapsed"] < budget):
        step = state["step"]
        t0 = time.perf_counter()
        done = step / total if total is not None else state["elapsed"] / (budget or 1.0)
        for g in optimizer.param_groups:
            g["lr"] = lr_at(done, config)
        batch = next(stream)
        if batch.step != step:
            raise TrainError(f"the batch stream gave step {batch.step} for step {step}")
        loss = step_loss(model, batch, config)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        with torch.no_grad():  # as CLIP: the temperature is clamped at 100
            model.logit_scale.clamp_(0, math.log(100))
        state["step"] = step + 1
        state["elapsed"] += time.perf_counter() - t0
        value = float(loss.detach())
        state["losses"].append((step, value))
        bar.update(1)
        rate = len(batch.texts) / (time.perf_counter() - t0)
        bar.set_postfix(loss=f"{value:.3f}", images_per_s=f"{rate:.0f}")
        if on_checkpoint is not None and state["step"] % config.checkpoint_every == 0:
            on_checkpoint(state)
    bar.close()
    del stream  # ends the workers
    return state


def step_loss(model: Any, batch: Batch, config: TrainConfig) -> torch.Tensor:
    """The loss of one batch (:func:`loss.clip_loss`), the text tower run once per
    distinct caption over the captions' tokens only (:func:`model.text_features`)."""
    with training_autocast(config.precision), _math_attention():
        image = model.encode_image(batch.images, normalize=True)  # [B, D]
        text = text_features(model, batch.tokens)[batch.inverse]  # [U, D] -> [B, D]
        scale = model.logit_scale.exp()
        return clip_loss(image.float(), text.float(), scale.float(), batch.exclude)


def tokenizer_for(cfg_file: Path, arch: str, init: str | None) -> Any:
    """The tokenizer of the run's model (a tag's architecture when fine-tuning from a tag)."""
    name = arch if init is not None and not Path(init).is_file() else cfg_file.stem
    return open_clip.get_tokenizer(name)


def _card_json(path: Path) -> dict[str, Any]:
    return dict(json.loads(path.read_text())) if path.is_file() else {}


def train(
    data_dir: Path,
    out: Path,
    config: TrainConfig,
    progress: bool = True,
    stop_at: int | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """Train (or resume) into run directory ``out``; returns the card.

    Resuming needs the same config and data as the run in ``out`` was started with.
    stop_at: leave off after that step, checkpointed, as a killed run would (a later call
    resumes there). workers: background processes preparing batches (0: none; the
    result is the same)."""
    from clipnav.tools.grounding.evaluate import validate
    from clipnav.tools.grounding.plots import plot_loss

    wall0 = time.perf_counter()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    data, train_idx, val_idx = training_data(Path(data_dir), config)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"config": asdict(config), "data": str(Path(data_dir).resolve())}
    name, model, optimizer, state = _start(out, config, settings)
    size = image_size(json.loads((out / "model.json").read_text()))
    batcher = Batcher(data, train_idx, model, size, config.through_doors)

    def checkpoint(st: dict[str, Any]) -> None:
        saved = {"model": model.state_dict(), "optimizer": optimizer.state_dict(), "state": st}
        _atomic_save({"settings": settings, **saved}, out / "state.pt")

    tokenizer = tokenizer_for(out / "model.json", name, config.init)
    train_steps(
        model,
        optimizer,
        batcher,
        config,
        state,
        tokenizer,
        stop=stop_at,
        progress=progress,
        on_checkpoint=checkpoint,
        workers=workers,
    )
    checkpoint(state)
    model.eval()
    _atomic_save(model.state_dict(), out / "model.pt")
    val = validate(model, tokenizer, data, val_idx) if len(val_idx) else {}
    plot_loss(state["losses"], out / "loss.png", title=f"{name} on {Path(data_dir).name}")
    card = _card(out, config, settings, name, model, data, len(batcher), val_idx, state, val)
    card["wall_seconds"] = round(card["wall_seconds"] + time.perf_counter() - wall0, 1)
    (out / "card.json").write_text(json.dumps(card, indent=1) + "\n")
    return card


def training_data(data_dir: Path, config: TrainConfig) -> tuple[GroundingData, Any, Any]:
    """(data, train indices, val indices) of a data directory, refused where it has no
    "train" split, holds style-B scenes, or lacks the surface masks ``repaint`` needs."""
    data = load_data(data_dir)
    train_idx = data.split_indices("train")
    val_idx = data.split_indices("val")
    if len(train_idx) == 0:
        splits = sorted({e.split for e in data.scenes.values()})
        raise TrainError(
            f"{data_dir} has no 'train' split (it has {splits}); benchmark data is for "
            "evaluation only: make training data with --apartments or --scene"
        )
    styles = sorted({data.scenes[data.records[i].scene].style for i in train_idx} - {""})
    if "B" in styles:
        raise TrainError("the training data holds style-B scenes; style B is never trained on")
    if config.augment and config.repaint > 0 and data.surfaces is None:
        raise TrainError(
            f"--repaint needs data with surface masks; {data_dir} was made before "
            "grounding-data kept them: render it again into a new --out, or train with "
            "--repaint 0"
        )
    return data, train_idx, val_idx


def _start(
    out: Path, config: TrainConfig, settings: dict[str, Any]
) -> tuple[str, Any, torch.optim.Optimizer, dict[str, Any]]:
    """(model name, model, optimizer, state): fresh, or resumed from ``out/state.pt``
    when it holds a run of the same ``settings`` (another run's is refused)."""
    saved = None
    if (out / "state.pt").is_file():
        saved = torch.load(out / "state.pt", weights_only=False)
        if saved["settings"] != settings:
            raise TrainError(
                f"{out} holds a run started with {saved['settings']}, not {settings}; "
                "use another --out to start a new run"
            )
    name, model_cfg = model_config(config.model)
    (out / "model.json").write_text(json.dumps(model_cfg, indent=1) + "\n")
    model: Any = build_model(out / "model.json", name, config.init)
    optimizer = make_optimizer(model, config)
    state: dict[str, Any] = {"step": 0, "elapsed": 0.0, "losses": []}
    if saved is not None:
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        state = saved["state"]
    return name, model, optimizer, state


def _card(
    out: Path,
    config: TrainConfig,
    settings: dict[str, Any],
    name: str,
    model: Any,
    data: GroundingData,
    train_views: int,
    val_idx: Any,
    state: dict[str, Any],
    validation: dict[str, Any],
) -> dict[str, Any]:
    """The run card (``wall_seconds``: the earlier sessions' wall time of a resumed run)."""
    previous = _card_json(out / "card.json")
    card = {
        "format": RUN_FORMAT,
        "kind": "learned",
        "model": name,
        "init": config.init,
        "data": settings["data"],
        "data_scenes": sorted(e.name for e in data.scenes.values() if e.split == "train"),
        "train_views": train_views,
        "val_views": int(len(val_idx)),
        "steps": state["step"],
        "samples_seen": state["step"] * min(config.batch, train_views),
        "train_seconds": round(state["elapsed"], 1),
        "wall_seconds": previous.get("wall_seconds", 0.0),
        "final_loss": round(float(np.mean([v for _, v in state["losses"][-20:]])), 4),
        "validation": validation,
        "config": asdict(config),
        "parameters": sum(p.numel() for p in model.parameters()),
        "machine": {
            "cpus": os.cpu_count(),
            "torch": torch.__version__,
            "cpu": platform.processor(),
        },
    }
    if "thresholds" in previous:
        card["thresholds"] = previous["thresholds"]
    return card
