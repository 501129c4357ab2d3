"""CLIP grounding through open_clip: one batched image forward per call, cached embeddings.

Score (see :mod:`navigator.scorers.base`): for image embedding ``i``, phrase embedding
``t`` and neutral embedding ``n`` (all unit length),

    g = sigmoid(s * (i.t - i.n)),   s = exp(model.logit_scale)

the softmax CLIP was trained with, over the two texts (phrase, neutral). ``n`` is the
normalised mean embedding of ``ClipConfig.neutral_prompts`` ("a photo of a room", "a photo
of a wall", "a photo of a floor"): g = 0.5 means "no better than a generic room". A model's
``logit_bias`` (SigLIP) cancels in the difference. Phrases are encoded as written (the
paper's keyphrases have no prompt template).

Images are preprocessed on tensors as the model's own eval transform does (resize only when
the render size differs from the model's, :mod:`navigator.scorers.clip_resize`, then
mean/std normalisation from ``model.visual.preprocess_cfg``), not through PIL image by image.

Which model and weights to load (:class:`ClipConfig`, its checks and the checkpoint
checks) is :mod:`navigator.scorers.clip_config`; its public names are importable here too.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import open_clip
import torch
from clipnav.navigator.scorers.base import (
    GroundingScorer,
    ScorerError,
    check_phrases,
    check_rgb,
    odds_to_score,
)
from clipnav.navigator.scorers.capability import thread_count
from clipnav.navigator.scorers.clip_config import CHECKPOINT_SUFFIXES as CHECKPOINT_SUFFIXES
from clipnav.navigator.scorers.clip_config import (
    DEFAULT_NEUTRAL_PROMPTS,
    NOT_A_CHECKPOINT,
    WEIGHTS_HOW_TO,
    ClipConfig,
    ClipWeightsError,
    check_model_name,
    not_a_checkpoint,
    register_config_file,
    resolve_pretrained,
)
from clipnav.navigator.scorers.clip_config import ClipModelError as ClipModelError
from clipnav.navigator.scorers.clip_config import check_checkpoint_file as check_checkpoint_file
from clipnav.navigator.scorers.clip_resize import EvalResize
from clipnav.navigator.scorers.clip_weights import weights_access
from clipnav.navigator.scorers.precision import InferencePrecision, Probe, resolve_precision
from clipnav.sim.types import Views


@dataclass(frozen=True)
class CacheStats:
    """Embedding cache counters since load (or the last ``clear_caches``)."""

    text_hits: int
    text_misses: int
    image_hits: int
    image_misses: int


def _image_key(img: np.ndarray) -> bytes:
    """128-bit hash of one (H, W, 3) uint8 image's shape and bytes."""
    h = hashlib.blake2b(str(img.shape).encode(), digest_size=16)
    h.update(np.ascontiguousarray(img).data)
    return h.digest()


class ClipScorer(GroundingScorer):
    """CLIP grounding scores (see the module docstring); build with :meth:`load`.

    ``precision`` (``ClipConfig.precision``) is resolved for ``device`` with ``probe``;
    ``self.precision`` is the one that runs and ``self.model`` the model converted to it.
    """

    is_oracle = False
    needs_segmentation = False

    def __init__(
        self,
        model: torch.nn.Module,
        preprocess_cfg: Mapping[str, Any],
        tokenizer: Callable[[list[str]], torch.Tensor],
        *,
        name: str,
        device: str = "cpu",
        image_cache_size: int = 256,
        neutral_prompts: Sequence[str] = DEFAULT_NEUTRAL_PROMPTS,
        precision: str = "fp32",
        probe: Probe | None = None,
    ) -> None:
        if not hasattr(model, "logit_scale") or not hasattr(model, "encode_image"):
            raise ScorerError(
                f"{type(model).__name__} is not a CLIP model (no logit_scale/encode_image)"
            )
        self.name = name
        self.device = torch.device(device)
        self.precision = resolve_precision(precision, self.device, probe)
        self._run = InferencePrecision(self.precision, self.device)
        # open_clip models (CLIP, CustomTextCLIP, CoCa, ...) share encode_image/encode_text
        # and logit_scale but no base class that declares them.
        self.model: Any = self._run.prepare(model.to(self.device))
        self.tokenizer = tokenizer
        self._transform = EvalResize.of(preprocess_cfg)
        self.image_size = self._transform.size
        mean = torch.as_tensor(preprocess_cfg.get("mean", open_clip.OPENAI_DATASET_MEAN))
        std = torch.as_tensor(preprocess_cfg.get("std", open_clip.OPENAI_DATASET_STD))
        self._mean = mean.float().view(1, -1, 1, 1).expand(1, 3, 1, 1).to(self.device)
        self._std = std.float().view(1, -1, 1, 1).expand(1, 3, 1, 1).to(self.device)
        # from the float32 model: a bf16 copy would round it
        self.logit_scale = float(torch.as_tensor(model.logit_scale).detach().exp().reshape(-1)[0])
        self.neutral_prompts = tuple(neutral_prompts)
        self.image_cache_size = image_cache_size
        self._text: dict[str, np.ndarray] = {}  # phrase -> (D,) float32, unit length
        self._images: OrderedDict[bytes, np.ndarray] = OrderedDict()  # LRU, image hash -> (D,)
        self._neutral: np.ndarray | None = None
        self._input: torch.Tensor | None = None  # [N, 3, h, w] float32, reused by preprocess
        self.clear_caches()

    @classmethod
    def load(cls, config: ClipConfig = ClipConfig()) -> ClipScorer:  # noqa: B008 - frozen
        """Create the open_clip model and tokenizer named by ``config``.

        Raises :class:`ClipModelError` for an unknown architecture (listing the valid ones)
        and :class:`ClipWeightsError`, saying how to provide weights, when they cannot load.
        """
        threads = thread_count(config.threads).threads
        if config.threads is not None or torch.get_num_threads() > threads:
            torch.set_num_threads(threads)  # auto only lowers it: cgroup quotas, SMT
        model_name = register_config_file(config.model_name)
        config = replace(config, model_name=model_name)
        check_model_name(config.model_name)
        pretrained, label = resolve_pretrained(config)
        # cached: loaded offline; else downloaded, or ClipWeightsError at once (no network)
        access = weights_access(config.model_name, config.pretrained, config.cache_dir)
        try:
            with access:
                model = open_clip.create_model(
                    config.model_name,
                    pretrained=pretrained,
                    device=config.device,
                    cache_dir=config.cache_dir,
                )
                tokenizer = open_clip.get_tokenizer(config.model_name, cache_dir=config.cache_dir)
        except Exception as exc:  # noqa: BLE001 - downloads and checkpoint readers raise many types
            if label == "random":
                raise  # nothing was to be loaded: not a weights problem
            lines = str(exc).strip().splitlines()
            reason = (lines[0][:300] if lines else type(exc).__name__).rstrip(".")
            if config.pretrained_is_path and not_a_checkpoint(str(pretrained)):
                # torch's text suggests loading unsafely: never pass it on
                raise ClipWeightsError(NOT_A_CHECKPOINT.format(path=pretrained)) from None
            if label == "hub":
                what = f"CLIP model {config.model_name} could not be loaded"
            elif config.pretrained_is_path:
                what = f"CLIP checkpoint {pretrained} could not be loaded into {config.model_name}"
            else:
                what = f"CLIP weights {config.model_name}/{config.pretrained} could not be loaded"
            raise ClipWeightsError(f"{what}: {reason}. {WEIGHTS_HOW_TO}") from exc
        return cls(
            model,
            open_clip.get_model_preprocess_cfg(model),
            tokenizer,
            name=f"clip:{config.model_name}/{label}",
            device=config.device,
            image_cache_size=config.image_cache_size,
            neutral_prompts=config.neutral_prompts,
            precision=config.precision,
        )

    @classmethod
    def from_model(
        cls,
        model: torch.nn.Module,
        preprocess_cfg: Mapping[str, Any] | None,
        tokenizer: Callable[[list[str]], torch.Tensor],
        name: str,
        *,
        device: str = "cpu",
        image_cache_size: int = 256,
        neutral_prompts: Sequence[str] = DEFAULT_NEUTRAL_PROMPTS,
        precision: str = "fp32",
        probe: Probe | None = None,
    ) -> ClipScorer:
        """Wrap an already built model (tests, benchmarks); preprocess_cfg None: the model's.
        ``model`` itself runs at fp32; other precisions run a converted copy."""
        cfg = (
            open_clip.get_model_preprocess_cfg(model) if preprocess_cfg is None else preprocess_cfg
        )
        return cls(
            model,
            cfg,
            tokenizer,
            name=name,
            device=device,
            image_cache_size=image_cache_size,
            neutral_prompts=neutral_prompts,
            precision=precision,
            probe=probe,
        )

    # -- caches -------------------------------------------------------------------------
    @property
    def cache_stats(self) -> CacheStats:
        return CacheStats(self._text_hits, self._text_misses, self._image_hits, self._image_misses)

    def begin_episode(self) -> None:
        """Forget cached image embeddings (texts stay cached). A miss batch's size changes
        an embedding's last bits, so without this an episode's scores would depend on the
        episodes run before it in the process (and a parallel run would differ from a
        serial one); within an episode, revisited views still hit."""
        self._images.clear()

    def clear_caches(self) -> None:
        self._text.clear()
        self._images.clear()
        self._neutral = None
        self._text_hits = self._text_misses = self._image_hits = self._image_misses = 0

    # -- encoding -----------------------------------------------------------------------
    def preprocess(self, rgb: np.ndarray, *, reuse_buffer: bool = False) -> torch.Tensor:
        """(N, H, W, 3) uint8 -> [N, 3, h, w] float32 normalised model input, on the device.

        reuse_buffer: when no resize is needed, write into a tensor kept between calls
        (overwritten by the next call; the decision loop's path), else a fresh one.
        """
        x = torch.from_numpy(np.ascontiguousarray(rgb)).to(self.device)  # [N, H, W, 3] uint8
        x = x.permute(0, 3, 1, 2)  # [N, 3, H, W] uint8, a view
        if tuple(x.shape[-2:]) != self.image_size:
            x = self._transform.resize(x.float().div_(255.0))  # [N, 3, h, w] in [0, 1]
            return (x - self._mean) / self._std
        if reuse_buffer:
            if self._input is None or self._input.shape != x.shape:
                with torch.inference_mode(False):  # a normal tensor: writable in either mode
                    self._input = torch.empty(x.shape, dtype=torch.float32, device=self.device)
            out = self._input.copy_(x)  # exact uint8 -> float32
        else:
            out = x.float()
        # in place, the same operations (so the same bits) as ((x / 255) - mean) / std
        return out.div_(255.0).sub_(self._mean).div_(self._std)

    def _encode_texts(self, texts: list[str]) -> np.ndarray:
        """[n, D] float32 unit embeddings of ``texts``, one text forward."""
        tokens = self.tokenizer(texts).to(self.device)  # [n, context_length] int64
        return self._run.encode_text(self.model, tokens).cpu().numpy()  # [n, D]

    def text_embeddings(self, phrases: Sequence[str]) -> np.ndarray:
        """[n_phrases, D] unit embeddings; uncached phrases are encoded one per forward, so
        the text cache (filled by earlier episodes) never changes a score."""
        missing = list(dict.fromkeys(p for p in phrases if p not in self._text))
        self._text_misses += len(missing)
        self._text_hits += len(phrases) - len(missing)
        with torch.inference_mode():
            for p in missing:  # one forward each: an embedding never depends on its batch
                self._text[p] = self._encode_texts([p])[0]
        return np.stack([self._text[p] for p in phrases])

    def neutral_embedding(self) -> np.ndarray:
        """(D,) unit vector: the normalised mean of the neutral prompts' embeddings."""
        if self._neutral is None:
            with torch.inference_mode():
                mean = self._encode_texts(list(self.neutral_prompts)).mean(axis=0)
            self._neutral = (mean / np.linalg.norm(mean)).astype(np.float32)
        return self._neutral

    def image_embeddings(self, rgb: np.ndarray) -> np.ndarray:
        """[n_views, D] unit embeddings of (n_views, H, W, 3) uint8 images.

        Views seen before (same bytes) come from the LRU cache; the rest go through the
        image tower together, in one batched forward pass.
        """
        keys = [_image_key(img) for img in rgb]
        found: dict[int, np.ndarray] = {}
        for i, key in enumerate(keys):
            hit = self._images.get(key)
            if hit is not None:
                self._images.move_to_end(key)
                found[i] = hit
        todo = [i for i in range(len(keys)) if i not in found]
        self._image_hits += len(found)
        self._image_misses += len(todo)
        if todo:
            with torch.inference_mode():
                views = rgb if len(todo) == len(rgb) else rgb[todo]  # no copy when all miss
                batch = self.preprocess(views, reuse_buffer=True)  # [n_todo, 3, h, w]
                emb = self._run.encode_image(self.model, batch)  # [n_todo, D] float32
            for i, e in zip(todo, emb.cpu().numpy(), strict=True):
                found[i] = e
                if self.image_cache_size:
                    self._images[keys[i]] = e
                    if len(self._images) > self.image_cache_size:
                        self._images.popitem(last=False)
        return np.stack([found[i] for i in range(len(keys))])

    def score(self, views: Views, phrases: Sequence[str]) -> np.ndarray:
        """(n_views, n_phrases) float64 in [0, 1]: sigmoid(s * (cos(i, t) - cos(i, n)))."""
        phrases = check_phrases(phrases)
        rgb = check_rgb(views)
        image = self.image_embeddings(rgb).astype(np.float64)  # [n_views, D]
        text = self.text_embeddings(phrases).astype(np.float64)  # [n_phrases, D]
        neutral = self.neutral_embedding().astype(np.float64)  # [D]
        log_odds = self.logit_scale * (image @ text.T - (image @ neutral)[:, None])
        return odds_to_score(log_odds)
