"""Grounding metrics (pure functions): ROC AUC and four-view top-1 accuracy."""

from __future__ import annotations

import numpy as np
from clipnav.sim.errors import ConfigError
from scipy.stats import rankdata


def roc_auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``scores`` for the boolean labels ``positive``.

    The Mann-Whitney form: AUC = (R+ - n+ (n+ + 1) / 2) / (n+ n-), R+ the sum of the
    positives' ranks among all scores (ties get their average rank, so a tie counts 1/2).
    It is the probability that a random positive scores above a random negative.
    Needs at least one positive and one negative.
    """
    s = np.asarray(scores, dtype=np.float64).ravel()
    y = np.asarray(positive, dtype=bool).ravel()
    if s.shape != y.shape:
        raise ConfigError(f"scores {s.shape} and labels {y.shape} differ in shape")
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        raise ConfigError(f"AUC needs positives and negatives, got {n_pos} and {n_neg}")
    ranks = rankdata(s)  # average ranks for ties, 1-based
    return float((ranks[y].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def four_view_top1(scores: np.ndarray, truth: np.ndarray) -> tuple[float, int]:
    """(accuracy, cases) of "which of the four views shows it" where exactly one does.

    scores: (P, 4) per pose and view. truth: (P, 4) with 1 (shows), 0 (does not) and -1
    (neither); a pose counts when one view is 1 and the other three are 0. A pose is right
    when the shown view has the highest score; when k views share that highest score it
    earns 1/k (so constant scores give chance, 0.25). NaN accuracy when no pose counts.
    """
    s = np.asarray(scores, dtype=np.float64)
    t = np.asarray(truth)
    if s.shape != t.shape or s.ndim != 2:
        raise ConfigError(f"scores {s.shape} and truth {t.shape} must both be (P, 4)")
    usable = ((t == 1).sum(axis=1) == 1) & ((t == 0).sum(axis=1) == t.shape[1] - 1)
    if not usable.any():
        return float("nan"), 0
    s, t = s[usable], t[usable]
    best = s.max(axis=1, keepdims=True)
    at_best = s == best
    shown = t == 1
    credit = (at_best & shown).any(axis=1) / at_best.sum(axis=1)
    return float(credit.mean()), int(usable.sum())
