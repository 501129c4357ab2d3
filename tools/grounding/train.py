"""Train an open_clip grounder on grounding data with ``open_clip.ClipLoss``.

AdamW (no weight decay on gains, biases and the logit scale), linear warm-up then cosine
decay, driven by elapsed training time when training for ``minutes`` (step-time estimates
from the first steps are wrong on a loaded machine) or by the step when for ``steps``.
Captions are re-drawn from the templates every step; images get colour-safe augmentation
(brightness and contrast, horizontal flips); with ``recolour`` > 0 (off by default) a
view whose caption names no colour ("the bathroom", "water the plant") has its colour
channels permuted with that chance, so that rooms and objects are told by shape and
layout rather than one style's palette, while every caption with a colour word still sees
the true colours; with ``repaint`` > 0 (0.5 by default) a view's walls, ceiling, doors and
door and window frames are repainted in random colours of the table with that chance (data
keeps each pixel's surface class), which is true for every caption. Step ``k`` draws its
batch from ``PCG64([seed, k])``, so a run killed and resumed from its checkpoint continues
exactly as an uninterrupted one.

The run directory is :class:`~navigator.scorers.run_dir.RunDir` (model.json, model.pt,
state.pt, card.json, loss.png). ``state.pt`` (model, optimiser, step, losses) holds
tensors and plain values only and is read back with ``torch.load(weights_only=True)``:
a file that holds anything else is refused, and nothing in it runs.
"""

from __future__ import annotations

import contextlib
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
import torch.nn.functional as F
from clipnav.navigator.scorers.precision import training_autocast
from clipnav.navigator.scorers.run_dir import RUN_FORMAT, RunDir
from clipnav.sim.apartment.styles import COLOURS
from clipnav.sim.errors import ClipNavError
from clipnav.tools.grounding.captions import ViewContent, content_of, sample_caption
from clipnav.tools.grounding.config import TrainConfig
from clipnav.tools.grounding.labels import SURFACES
from clipnav.tools.grounding.model import build_model, image_size, model_config
from clipnav.tools.grounding.shards import GroundingData, load_data
from tqdm import tqdm

COLOUR_WORDS: frozenset[str] = frozenset(w for c in COLOURS.values() for w in c.words)
RECOLOUR_STREAM = 0xC010
"""Third word of the recolouring generator's seed (the batch stream stays as it was)."""
REPAINT_STREAM = 0x5EF1
"""Third word of the repainting generator's seed."""
REPAINTED: tuple[str, ...] = ("wall", "ceiling", "trim")
"""The surfaces ``--repaint`` repaints (names of :data:`SURFACES`; "trim" is doors and
door and window frames). Not floors: repainting them too (measured at 0.5 and 0.25) cost
seen-style bedrooms, dining rooms and offices more room AUC than it gained unseen;
carpet, wood and tile colours tell those rooms apart."""
COLOUR_TABLE = torch.tensor([c.rgb for c in COLOURS.values()], dtype=torch.float32)
"""[C, 3] the colour table's RGB, the colours ``repaint`` draws from."""
PERMUTATIONS = torch.tensor([[0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]])
"""The colour-channel orders other than RGB."""


def permute_channels(x: torch.Tensor, rows: np.ndarray, rng: np.random.Generator) -> torch.Tensor:
    """``x`` ([B, 3, H, W]) with each ``rows`` (bool (B,)) image's channels in a random
    order other than RGB; the other images unchanged."""
    which = torch.from_numpy(np.flatnonzero(rows))
    order = PERMUTATIONS[rng.integers(0, len(PERMUTATIONS), len(which))]
    out = x.clone()
    out[which] = torch.gather(x[which], 1, order[:, :, None, None].expand(-1, -1, *x.shape[2:]))
    return out


def recolour(
    pixels: torch.Tensor, texts: list[str], chance: float, seed: int, step: int
) -> torch.Tensor:
    """``pixels`` with the channels of images whose caption names no colour permuted with
    ``chance``, drawn from its own stream ``PCG64([seed, step, RECOLOUR_STREAM])``."""
    rng = np.random.Generator(np.random.PCG64([seed, step, RECOLOUR_STREAM]))
    rows = np.array([not names_colour(t) for t in texts]) & (rng.random(len(texts)) < chance)
    return permute_channels(pixels, rows, rng) if rows.any() else pixels


def repaint(
    pixels: torch.Tensor,
    surfaces: torch.Tensor,
    chance: float,
    seed: int,
    step: int,
    kinds: tuple[str, ...] = REPAINTED,
) -> torch.Tensor:
    """``pixels`` ([B, 3, H, W] in [0, 1]) with, in each image chosen with ``chance``, every
    surface of ``kinds`` (by ``surfaces``, [B, H, W] SURFACES ids) repainted: its pixels
    scaled per channel so that their mean becomes a random colour of the table (shading
    and tile patterns stay). No caption names the colour of a wall, ceiling or frame, so
    every caption stays true. Drawn from its own stream ``PCG64([seed, step,
    REPAINT_STREAM])``."""
    rng = np.random.Generator(np.random.PCG64([seed, step, REPAINT_STREAM]))
    b = len(pixels)
    rows = torch.from_numpy(np.flatnonzero(rng.random(b) < chance))
    table = COLOUR_TABLE.to(pixels.dtype)
    target = table[torch.from_numpy(rng.integers(0, len(table), (len(rows), len(kinds))))]
    target = target * torch.from_numpy(rng.uniform(0.8, 1.1, (len(rows), len(kinds), 1))).to(
        pixels.dtype
    )  # [R, K, 3]
    if not len(rows):
        return pixels
    x, ids = pixels[rows], surfaces[rows]
    painted = x.clone()
    for j, kind in enumerate(kinds):
        mask = ids == SURFACES.index(kind)  # [R, H, W]
        count = mask.sum(dim=(1, 2))
        if not count.any():
            continue
        mean = (x * mask[:, None]).sum(dim=(2, 3)) / count.clamp(min=1)[:, None]  # [R, 3]
        gain = (target[:, j] / mean.clamp(min=0.02)).clamp(0.2, 5.0)
        painted = torch.where(mask[:, None], x * gain[:, :, None, None], painted)
    out = pixels.clone()
    out[rows] = painted.clamp_(0.0, 1.0)
    return out


def names_colour(caption: str) -> bool:
    """True when the caption has a colour word ("the green plant")."""
    return not COLOUR_WORDS.isdisjoint(caption.split())


class TrainError(ClipNavError):
    """Training cannot start or resume."""


def lr_at(progress: float, config: TrainConfig) -> float:
    """Learning rate at ``progress`` in [0, 1]: linear warm-up to ``lr``, cosine to 0."""
    p = min(max(progress, 0.0), 1.0)
    if config.warmup > 0 and p < config.warmup:
        return config.lr * p / config.warmup
    q = (p - config.warmup) / (1.0 - config.warmup)
    return config.lr * 0.5 * (1.0 + math.cos(math.pi * q))


class Batcher:
    """Image tensors and re-drawn captions for training steps (views without a caption
    are left out)."""

    def __init__(
        self,
        data: GroundingData,
        indices: np.ndarray,
        model: Any,
        size: int,
        through_doors: bool = False,
    ) -> None:
        self.data = data
        contents = [
            content_of(data.records[i], data.things(int(i)), through_doors=through_doors)
            for i in indices
        ]
        keep = [k for k, c in enumerate(contents) if c.room is not None or c.objects]
        if not keep:
            raise TrainError("no training view has a caption (no room or object in view)")
        self.indices = indices[keep]
        self.contents: list[ViewContent] = [contents[k] for k in keep]
        self.size = size
        cfg = open_clip.get_model_preprocess_cfg(model)
        self.mean = torch.tensor(cfg.get("mean", open_clip.OPENAI_DATASET_MEAN)).view(1, 3, 1, 1)
        self.std = torch.tensor(cfg.get("std", open_clip.OPENAI_DATASET_STD)).view(1, 3, 1, 1)

    def __len__(self) -> int:
        return len(self.indices)

    def pixels(
        self,
        rows: np.ndarray,
        rng: np.random.Generator | None,
        repainted: tuple[float, int, int] | None = None,
    ) -> torch.Tensor:
        """[B, 3, s, s] float32 in [0, 1] for data rows; augmented when ``rng`` is given;
        with ``repainted`` = (chance, seed, step) structure surfaces repainted first."""
        x = torch.from_numpy(self.data.images[self.indices[rows]]).permute(0, 3, 1, 2).float()
        x = x.div_(255.0)  # [B, 3, S, S] in [0, 1]
        if repainted is not None:
            if self.data.surfaces is None:
                raise TrainError("--repaint needs data with surface masks")
            surfaces = torch.from_numpy(self.data.surfaces[self.indices[rows]])
            x = repaint(x, surfaces, *repainted)
        if rng is not None:
            b = len(rows)
            gain = torch.from_numpy(rng.uniform(0.75, 1.25, (b, 1, 1, 1))).float()
            contrast = torch.from_numpy(rng.uniform(0.75, 1.25, (b, 1, 1, 1))).float()
            mean = x.mean(dim=(1, 2, 3), keepdim=True)
            x = ((x - mean) * contrast + mean) * gain
            flip = torch.from_numpy(rng.random(b) < 0.5)
            x[flip] = x[flip].flip(-1)
            x = x.clamp_(0.0, 1.0)
        if x.shape[-1] != self.size:
            x = F.interpolate(x, size=(self.size, self.size), mode="bicubic", antialias=True)
            x = x.clamp_(0.0, 1.0)
        return x

    def normalise(self, x: torch.Tensor) -> torch.Tensor:
        """Model input from :meth:`pixels`."""
        return (x - self.mean) / self.std

    def images(self, rows: np.ndarray, rng: np.random.Generator | None) -> torch.Tensor:
        """[B, 3, s, s] float32 model input for data rows; augmented when ``rng`` is given."""
        return self.normalise(self.pixels(rows, rng))

    def captions(self, rows: np.ndarray, rng: np.random.Generator) -> list[str]:
        out = []
        for r in rows:
            c = sample_caption(self.contents[int(r)], rng)
            out.append(c if c is not None else "a photo of a room")
        return out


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
) -> dict[str, Any]:
    """Run steps from ``state["step"]`` until the budget (or step ``stop``) is spent.

    state: step, elapsed (training seconds), losses [(step, loss)]; updated in place."""
    loss_fn = open_clip.ClipLoss()
    tokens: dict[str, torch.Tensor] = {}
    budget = None if config.minutes is None else config.minutes * 60.0
    total = config.steps
    bar = tqdm(total=total, initial=state["step"], unit="step", disable=not progress)
    model.train()
    while True:
        step = state["step"]
        if stop is not None and step >= stop:
            break
        if total is not None and step >= total:
            break
        if budget is not None and state["elapsed"] >= budget:
            break
        t0 = time.perf_counter()
        done = step / total if total is not None else state["elapsed"] / (budget or 1.0)
        for g in optimizer.param_groups:
            g["lr"] = lr_at(done, config)
        rng = np.random.Generator(np.random.PCG64([config.seed, step]))
        rows = rng.choice(len(batcher), size=min(config.batch, len(batcher)), replace=False)
        repaints = config.augment and config.repaint > 0
        repainted = (config.repaint, config.seed, step) if repaints else None
        pixels = batcher.pixels(rows, rng if config.augment else None, repainted)
        texts = batcher.captions(rows, rng)
        if config.augment and config.recolour > 0:
            pixels = recolour(pixels, texts, config.recolour, config.seed, step)
        images = batcher.normalise(pixels)
        missing = [t for t in dict.fromkeys(texts) if t not in tokens]
        if missing:
            for t, tok in zip(missing, tokenizer(missing), strict=True):
                tokens[t] = tok
        text = torch.stack([tokens[t] for t in texts])  # [B, context_length] int64
        with training_autocast(config.precision), _math_attention():
            out = model(images, text)
            if isinstance(out, dict):
                img_f, txt_f, scale = (
                    out["image_features"],
                    out["text_features"],
                    out["logit_scale"],
                )
            else:
                img_f, txt_f, scale = out[:3]
            loss = loss_fn(img_f.float(), txt_f.float(), scale.float())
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
        bar.set_postfix(
            loss=f"{value:.3f}", images_per_s=f"{len(rows) / (time.perf_counter() - t0):.0f}"
        )
        if on_checkpoint is not None and state["step"] % config.checkpoint_every == 0:
            on_checkpoint(state)
    bar.close()
    return state


def tokenizer_for(cfg_file: Path, arch: str, init: str | None) -> Any:
    """The tokenizer of the run's model (a tag's architecture when fine-tuning from a tag)."""
    name = arch if init is not None and not Path(init).is_file() else cfg_file.stem
    return open_clip.get_tokenizer(name)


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
) -> dict[str, Any]:
    """Train (or resume) into run directory ``out``; returns the card.

    Resuming needs the same config and data as the run in ``out`` was started with.
    stop_at: leave off after that step, checkpointed, as a killed run would (a later call
    resumes there)."""
    from clipnav.tools.grounding.evaluate import validate

    wall0 = time.perf_counter()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    out = Path(out)
    run = RunDir(out)
    settings = {"config": asdict(config), "data": str(Path(data_dir).resolve())}
    saved = _resumed(run, settings)  # before the data is read: a bad state stops it all
    previous = run.read_card()  # a malformed card stops the run before anything is written
    data = load_data(Path(data_dir))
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
    name, model_cfg = model_config(config.model)
    cfg_file = run.model_config
    state_file = run.state
    out.mkdir(parents=True, exist_ok=True)
    run.write_model_config(model_cfg)
    model: Any = build_model(cfg_file, name, config.init)
    optimizer = make_optimizer(model, config)
    state: dict[str, Any] = {"step": 0, "elapsed": 0.0, "losses": []}
    if saved is not None:
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        state = saved["state"]
    batcher = Batcher(data, train_idx, model, image_size(model_cfg), config.through_doors)

    def checkpoint(st: dict[str, Any]) -> None:
        _atomic_save(
            {
                "settings": settings,
                "model": model.state_dict(),
                "optimizer": optimizer.state_dict(),
                "state": st,
            },
            state_file,
        )

    tokenizer = tokenizer_for(cfg_file, name, config.init)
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
    )
    checkpoint(state)
    model.eval()
    _atomic_save(model.state_dict(), run.checkpoint)
    val = validate(model, tokenizer, data, val_idx) if len(val_idx) else {}
    from clipnav.tools.grounding.plots import plot_loss

    plot_loss(state["losses"], run.loss_plot, title=f"{name} on {Path(data_dir).name}")
    card = {
        "format": RUN_FORMAT,
        "kind": "learned",
        "model": name,
        "init": config.init,
        "data": settings["data"],
        "data_scenes": sorted(e.name for e in data.scenes.values() if e.split == "train"),
        "train_views": len(batcher),
        "val_views": int(len(val_idx)),
        "steps": state["step"],
        "samples_seen": state["step"] * min(config.batch, len(batcher)),
        "train_seconds": round(state["elapsed"], 1),
        "wall_seconds": round(previous.get("wall_seconds", 0.0) + time.perf_counter() - wall0, 1),
        "final_loss": round(float(np.mean([v for _, v in state["losses"][-20:]])), 4),
        "validation": val,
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
    run.write_card(card)
    return card
