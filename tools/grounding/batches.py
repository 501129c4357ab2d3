"""Training batches of grounding data, prepared ahead of the step that trains on them.

A step's batch holds the views it trains on, their augmented pixels, a caption drawn
anew for each view, the tokens of the distinct captions and, per pair of views, whether
a view's caption is true (or may be true) of the other view, which then is no negative
for it. Step ``k``'s batch is a function of (seed, k) alone (``PCG64([seed, k])`` draws
its views, augmentation and captions), so it is the same in whichever process prepares
it and whether or not the run was resumed: :func:`batch_stream` prepares batches in
background worker processes while the model trains on the one before.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import open_clip
import torch
import torch.nn.functional as F
from clipnav.tools.grounding.augment import recolour, repaint
from clipnav.tools.grounding.captions import (
    ViewContent,
    content_of,
    plausible_keys,
    sample_caption_keys,
)
from clipnav.tools.grounding.config import TrainConfig, TrainError
from clipnav.tools.grounding.shards import GroundingData

FALLBACK_CAPTION = "a photo of a room"


@dataclass
class Batch:
    """One step's training input.

    images: [B, 3, s, s] float32 model input; texts: the B captions; tokens: [U, n_ctx]
    int64, the tokens of the U distinct captions in order of first use; inverse: [B]
    int64, caption b is row ``inverse[b]`` of ``tokens``; exclude: [B, B] bool or None,
    True where caption j is true or may be true of view i (i != j): left out of both
    softmaxes of the loss."""

    step: int
    images: torch.Tensor
    texts: list[str]
    tokens: torch.Tensor
    inverse: torch.Tensor
    exclude: torch.Tensor | None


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
        keys = [plausible_keys(data.records[int(i)], data.things(int(i))) for i in self.indices]
        self.key_ids = {k: j for j, k in enumerate(sorted(set().union(*keys)))}
        self.plausible = np.zeros((len(keys), len(self.key_ids)), dtype=bool)  # [n, K]
        for row, ks in enumerate(keys):
            self.plausible[row, [self.key_ids[k] for k in ks]] = True
        poses: dict[tuple[str, tuple[float, float, float]], list[int]] = {}
        for row, i in enumerate(self.indices):
            r = data.records[int(i)]
            poses.setdefault((r.scene, r.pose), []).append(row)
        self.poses = [np.array(g, dtype=np.int64) for g in poses.values()]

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
        return [t for t, _ in self.caption_keys(rows, rng)]

    def caption_keys(
        self, rows: np.ndarray, rng: np.random.Generator
    ) -> list[tuple[str, tuple[str, ...]]]:
        """Per row a caption drawn anew and what it claims (:func:`sample_caption_keys`)."""
        out = []
        for r in rows:
            drawn = sample_caption_keys(self.contents[int(r)], rng)
            out.append(drawn if drawn is not None else (FALLBACK_CAPTION, ()))
        return out

    def draw_rows(self, rng: np.random.Generator, batch: int, pose_groups: float) -> np.ndarray:
        """(B,) distinct rows: ``pose_groups`` of them as all the rows of whole poses
        drawn at random (the last one cut to fit), the rest uniform among the others."""
        size = min(batch, len(self))
        if pose_groups <= 0.0:
            return rng.choice(len(self), size=size, replace=False)
        want = round(size * pose_groups)
        grouped: list[np.ndarray] = []
        count = 0
        for g in rng.permutation(len(self.poses)):
            if count >= want:
                break
            grouped.append(self.poses[int(g)])
            count += len(self.poses[int(g)])
        chosen = np.concatenate(grouped)[:want] if grouped else np.zeros(0, np.int64)
        taken = np.zeros(len(self), dtype=bool)
        taken[chosen] = True
        order = rng.permutation(len(self))
        rest = order[~taken[order]][: size - len(chosen)]
        return np.concatenate([chosen, rest])

    def exclusions(self, rows: np.ndarray, claims: list[tuple[str, ...]]) -> torch.Tensor:
        """[B, B] bool: True where every key of caption j (``claims[j]``) is plausible of
        view ``rows[i]`` (:func:`plausible_keys`), i != j."""
        b = len(rows)
        plausible = self.plausible[rows]  # [B, K]
        out = np.ones((b, b), dtype=bool)
        for j, keys in enumerate(claims):
            if not keys or any(k not in self.key_ids for k in keys):
                out[:, j] = False
                continue
            for k in keys:
                out[:, j] &= plausible[:, self.key_ids[k]]
        np.fill_diagonal(out, False)
        return torch.from_numpy(out)

    def batch(self, step: int, config: TrainConfig, tokenizer: Any) -> Batch:
        """Step ``step``'s batch, drawn from ``PCG64([config.seed, step])``."""
        rng = np.random.Generator(np.random.PCG64([config.seed, step]))
        rows = self.draw_rows(rng, config.batch, config.pose_groups)
        repaints = config.augment and config.repaint > 0
        repainted = (config.repaint, config.seed, step) if repaints else None
        pixels = self.pixels(rows, rng if config.augment else None, repainted)
        drawn = self.caption_keys(rows, rng)
        texts = [t for t, _ in drawn]
        if config.augment and config.recolour > 0:
            pixels = recolour(pixels, texts, config.recolour, config.seed, step)
        distinct = list(dict.fromkeys(texts))
        where = {t: k for k, t in enumerate(distinct)}
        exclude = self.exclusions(rows, [c for _, c in drawn]) if config.exclude_true else None
        return Batch(
            step,
            self.normalise(pixels),
            texts,
            tokenizer(distinct),
            torch.tensor([where[t] for t in texts], dtype=torch.int64),
            exclude,
        )


class _Steps(torch.utils.data.IterableDataset):  # type: ignore[type-arg]
    """The batches of steps ``start, start + 1, ... < stop``; worker ``w`` of ``n``
    prepares steps ``start + w, start + w + n, ...`` (the loader takes them in turn, so
    they arrive in step order)."""

    def __init__(
        self, batcher: Batcher, config: TrainConfig, tokenizer: Any, start: int, stop: int
    ) -> None:
        self.batcher, self.config, self.tokenizer = batcher, config, tokenizer
        self.start, self.stop = start, stop

    def __iter__(self) -> Iterator[Batch]:
        info = torch.utils.data.get_worker_info()
        w, n = (0, 1) if info is None else (info.id, info.num_workers)
        tokenizer = CachedTokenizer(self.tokenizer)
        for step in range(self.start + w, self.stop, n):
            yield self.batcher.batch(step, self.config, tokenizer)


class CachedTokenizer:
    """A tokenizer that remembers the tokens of every caption it has seen (captions
    repeat: a training run draws a few thousand distinct ones)."""

    def __init__(self, tokenizer: Any) -> None:
        self.tokenizer = tokenizer
        self.cache: dict[str, torch.Tensor] = {}

    def __call__(self, texts: list[str]) -> torch.Tensor:
        """[len(texts), n_ctx] int64."""
        missing = [t for t in dict.fromkeys(texts) if t not in self.cache]
        if missing:
            self.cache.update(zip(missing, self.tokenizer(missing), strict=True))
        return torch.stack([self.cache[t] for t in texts])


def batch_stream(
    batcher: Batcher,
    config: TrainConfig,
    tokenizer: Any,
    start: int,
    stop: int,
    workers: int = 1,
) -> Iterator[Batch]:
    """The batches of steps ``start ... stop - 1`` in order, prepared by ``workers``
    background processes (two batches ahead each) or, with 0, in the calling thread."""
    steps = _Steps(batcher, config, tokenizer, start, stop)
    if workers == 0:
        return iter(steps)
    loader = torch.utils.data.DataLoader(
        steps, batch_size=None, num_workers=workers, prefetch_factor=2
    )
    return iter(loader)
