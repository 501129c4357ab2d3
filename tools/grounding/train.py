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

The run directory is :class:`~navigator.scorers.run_dir.RunDir` (model.json, model.pt,
state.pt, card.json, loss.png). ``state.pt`` (model, optimiser, step, losses) holds
tensors and plain values only and is read back with ``torch.load(weights_only=True)``:
a file that holds anything else is refused, and nothing in it runs.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import open_clip
import torch
from clipnav.navigator.scorers import capability
from clipnav.navigator.scorers.precision import training_autocast, training_precision
from clipnav.navigator.scorers.run_dir import RUN_FORMAT, RunDir
from clipnav.tools.grounding.augment import names_colour, permute_channels, recolour, repaint
from clipnav.tools.grounding.batches import Batch, Batcher, batch_stream
from clipnav.tools.grounding.config import TrainConfig, TrainError
from clipnav.tools.grounding.loss import clip_loss
from clipnav.tools.grounding.model import build_model, image_size, model_config, text_features
from clipnav.tools.grounding.shards import GroundingData, load_data
from tqdm import tqdm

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


def machine_card(threads: capability.ThreadChoice) -> dict[str, Any]:
    """The card's machine: CPU, usable CPUs, torch threads and why, torch version."""
    cpu = capability.probe_cpu()
    return {
        "cpu": cpu.model,
        "cpu_flags": list(cpu.flags),
        "bf16": cpu.bf16_note,
        "cpus": capability.usable_cpus()[0],
        "threads": threads.threads,
        "threads_reason": threads.reason,
        "torch": torch.__version__,
    }


def _resumed(run: RunDir, settings: dict[str, Any]) -> dict[str, Any] | None:
    """The saved training state of ``run`` (None for a new run); TrainError when it is
    not a state this code wrote, or a run started with other settings."""
    if not run.state.is_file():
        return None
    saved = run.read_state()
    if saved["settings"] != settings:
        raise TrainError(
            f"{run.path} holds a run started with {saved['settings']}, not {settings}; "
            "use another --out to start a new run"
        )
    return saved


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
    threads = capability.thread_count(config.threads)
    torch.set_num_threads(threads.threads)
    precision = training_precision(config.precision)  # recorded in the card, with why
    torch.manual_seed(config.seed)
    out = Path(out)
    run = RunDir(out)
    settings = {"config": asdict(config), "data": str(Path(data_dir).resolve())}
    saved = _resumed(run, settings)  # before the data is read: a bad state stops it all
    previous = run.read_card()  # a malformed card stops the run before anything is written
    data, train_idx, val_idx = training_data(Path(data_dir), config)
    out.mkdir(parents=True, exist_ok=True)
    name, model, optimizer, state = _start(run, config, saved)
    size = image_size(json.loads(run.model_config.read_text()))
    batcher = Batcher(data, train_idx, model, size, config.through_doors)

    def checkpoint(st: dict[str, Any]) -> None:
        saved = {"model": model.state_dict(), "optimizer": optimizer.state_dict(), "state": st}
        _atomic_save({"settings": settings, **saved}, run.state)

    tokenizer = tokenizer_for(run.model_config, name, config.init)
    _say_if_busy(threads.threads)  # every input checked: now the cores matter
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
    _atomic_save(model.state_dict(), run.checkpoint)
    val = validate(model, tokenizer, data, val_idx) if len(val_idx) else {}
    plot_loss(state["losses"], run.loss_plot, title=f"{name} on {Path(data_dir).name}")
    card = _card(config, settings, name, model, data, len(batcher), val_idx, state, val)
    card |= _run_facts(previous, time.perf_counter() - wall0, precision, threads)
    run.write_card(card)
    return card


def _say_if_busy(threads: int) -> None:
    """One line on stderr when other processes keep the cores busy as training starts."""
    busy = capability.busy_warning(capability.other_cpu_use(), threads)
    if busy is not None:
        print(f"grounding-train: {busy}", file=sys.stderr)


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
    run: RunDir, config: TrainConfig, saved: dict[str, Any] | None
) -> tuple[str, Any, torch.optim.Optimizer, dict[str, Any]]:
    """(model name, model, optimizer, state): fresh, or resumed from ``saved`` (the run's
    state, :func:`_resumed`); writes the run's model config."""
    name, model_cfg = model_config(config.model)
    run.write_model_config(model_cfg)
    model: Any = build_model(run.model_config, name, config.init)
    optimizer = make_optimizer(model, config)
    state: dict[str, Any] = {"step": 0, "elapsed": 0.0, "losses": []}
    if saved is not None:
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        state = saved["state"]
    return name, model, optimizer, state


def _run_facts(
    previous: dict[str, Any],
    wall: float,
    precision: capability.PrecisionChoice,
    threads: capability.ThreadChoice,
) -> dict[str, Any]:
    """The card's wall time (with the earlier sessions' of a resumed run: ``previous`` is
    the card it left), the precision that ran and why, the machine, kept thresholds."""
    facts = {
        "wall_seconds": round(previous.get("wall_seconds", 0.0) + wall, 1),
        "precision": precision.precision,
        "precision_reason": precision.reason,
        "machine": machine_card(threads),
    }
    if "thresholds" in previous:
        facts["thresholds"] = previous["thresholds"]
    return facts


def _card(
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
    """The run card, less what :func:`train` adds (wall time, precision, machine,
    thresholds)."""
    return {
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
        "final_loss": round(float(np.mean([v for _, v in state["losses"][-20:]])), 4),
        "validation": validation,
        "config": asdict(config),
        "parameters": sum(p.numel() for p in model.parameters()),
    }
