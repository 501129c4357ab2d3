"""The training loss curve as a PNG (matplotlib Agg canvas made inside the function)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over ``window`` values (shorter at the start), same length."""
    c = np.cumsum(np.insert(values.astype(np.float64), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def plot_loss(losses: Sequence[tuple[int, float]], out: Path, title: str = "") -> Path:
    """Per-step ClipLoss (faint) and its 25-step trailing mean against the step."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if losses:
        steps = np.array([s for s, _ in losses])
        values = np.array([v for _, v in losses])
        ax.plot(steps, values, color="#9bb7e0", linewidth=0.7, label="loss per step")
        ax.plot(steps, smooth(values, 25), color="#1f4e9c", linewidth=1.6, label="25-step mean")
        ax.legend(loc="upper right")
    ax.set_xlabel("step")
    ax.set_ylabel("open_clip ClipLoss")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
