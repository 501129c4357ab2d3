"""The geometry of open_clip's eval transform on tensors: 'shortest' (resize + centre
crop), 'longest' (resize + centre pad with the fill colour) or 'squash', with antialiased
interpolation clamped to [0, 1] as PIL's uint8 resize is (:class:`EvalResize`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F


def _to_2tuple(size: int | Sequence[int]) -> tuple[int, int]:
    if isinstance(size, int):
        return size, size
    h, w = size[-2:]
    return int(h), int(w)


@dataclass(frozen=True)
class EvalResize:
    """size: (h, w) model input pixels; mode: shortest | longest | squash; interpolation:
    bicubic | bilinear; fill: the pad value of 'longest', in [0, 1]."""

    size: tuple[int, int]
    mode: str = "shortest"
    interpolation: str = "bicubic"
    fill: float = 0.0

    @classmethod
    def of(cls, preprocess_cfg: Mapping[str, Any]) -> EvalResize:
        """From a model's ``preprocess_cfg`` (open_clip's defaults where it says nothing)."""
        interpolation = str(preprocess_cfg.get("interpolation", "bicubic"))
        return cls(
            size=_to_2tuple(preprocess_cfg.get("size", 224)),
            mode=str(preprocess_cfg.get("resize_mode", "shortest")),
            interpolation="bilinear" if interpolation == "bilinear" else "bicubic",
            fill=float(preprocess_cfg.get("fill_color", 0)) / 255.0,
        )

    def _interp(self, x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        out = F.interpolate(
            x, size=size, mode=self.interpolation, align_corners=False, antialias=True
        )
        return out.clamp_(0.0, 1.0)  # PIL resizes in uint8, so it never overshoots

    def resize(self, x: torch.Tensor) -> torch.Tensor:
        """[N, 3, H, W] float in [0, 1] -> [N, 3, h, w], as the eval transform resizes."""
        th, tw = self.size
        h, w = x.shape[-2:]
        if (h, w) == (th, tw):
            return x
        if self.mode == "squash":
            return self._interp(x, (th, tw))
        if self.mode == "longest":
            scale = min(th / h, tw / w)
            nh, nw = max(1, round(h * scale)), max(1, round(w * scale))
            x = self._interp(x, (nh, nw))
            top, left = (th - nh) // 2, (tw - nw) // 2
            return F.pad(x, (left, tw - nw - left, top, th - nh - top), value=self.fill)
        if th == tw:  # torchvision Resize(int): shorter edge to th, longer edge truncated
            nh, nw = (th, int(th * w / h)) if h <= w else (int(tw * h / w), tw)
        else:
            scale = max(th / h, tw / w)
            nh, nw = round(h * scale), round(w * scale)
        x = self._interp(x, (nh, nw))
        top, left = int(round((nh - th) / 2.0)), int(round((nw - tw) / 2.0))
        return x[..., top : top + th, left : left + tw]
