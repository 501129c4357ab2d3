"""The contrastive loss: open_clip's ClipLoss, and excluded pairs against hand computation."""

from __future__ import annotations

import math

import open_clip
import torch
import torch.nn.functional as F
from clipnav.tools.grounding.loss import clip_loss


def test_without_exclusions_it_is_open_clip_s_clip_loss():
    torch.manual_seed(0)
    image = F.normalize(torch.randn(6, 8), dim=-1)
    text = F.normalize(torch.randn(6, 8), dim=-1)
    scale = torch.tensor(14.0)
    expected = open_clip.ClipLoss()(image, text, scale)
    assert torch.allclose(clip_loss(image, text, scale), expected, atol=1e-6)


def test_an_excluded_pair_leaves_both_softmaxes():
    # logits = s * I: caption 1 is also true of view 0, so it leaves row 0 (view 0's
    # softmax over captions) and column 1 (caption 1's softmax over views)
    s = 2.0
    exclude = torch.zeros(3, 3, dtype=torch.bool)
    exclude[0, 1] = True
    loss = clip_loss(torch.eye(3), torch.eye(3), torch.tensor(s), exclude)
    a = math.log(1 + math.exp(-s))  # one negative left
    b = math.log(1 + 2 * math.exp(-s))  # both negatives
    assert math.isclose(float(loss), ((a + 2 * b) / 3 + (a + 2 * b) / 3) / 2, rel_tol=1e-6)
    assert math.isclose(
        float(clip_loss(torch.eye(3), torch.eye(3), torch.tensor(s))), b, rel_tol=1e-6
    )
