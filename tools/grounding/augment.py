"""Colour-safe augmentation of training views: channel permutation (``recolour``) and
structure repainting (``repaint``). Each draws from its own stream of ``PCG64([seed,
step, STREAM])``, so a step's augmentation is the same in whichever process prepares it."""

from __future__ import annotations

import numpy as np
import torch
from clipnav.sim.apartment.styles import COLOURS
from clipnav.tools.grounding.labels import SURFACES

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
