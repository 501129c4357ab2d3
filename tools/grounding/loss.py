"""The grounder's contrastive loss: open_clip's ClipLoss, with pairs left out."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def clip_loss(
    image: torch.Tensor,
    text: torch.Tensor,
    scale: torch.Tensor,
    exclude: torch.Tensor | None = None,
) -> torch.Tensor:
    """CLIP's symmetric InfoNCE (``open_clip.ClipLoss`` on one process): logits
    ``scale * image @ text.T`` ([B, D] unit rows each, so [B, B]), the mean of the
    cross-entropies of each row (image -> its caption) and each column (caption -> its
    image) against the diagonal. ``exclude`` ([B, B] bool, False on the diagonal): the
    pairs it marks leave both softmaxes, e.g. a caption that is also true of another
    view is not counted as that view's negative."""
    logits = scale * image @ text.T  # [B, B]
    if exclude is not None:
        logits = logits.masked_fill(exclude, float("-inf"))
    labels = torch.arange(len(logits), device=logits.device)
    return (F.cross_entropy(logits, labels) + F.cross_entropy(logits.T, labels)) / 2
