"""ROC AUC, four-view top-1 and the calibration rule against hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from clipnav.sim.errors import ConfigError
from clipnav.tools.grounding.calibrate import best_threshold
from clipnav.tools.grounding.metrics import four_view_top1, roc_auc


def test_auc_by_hand():
    # positives 0.9, 0.4; negatives 0.5, 0.1: pairs (0.9>0.5, 0.9>0.1, 0.4<0.5, 0.4>0.1) -> 3/4
    assert roc_auc(np.array([0.9, 0.4, 0.5, 0.1]), np.array([1, 1, 0, 0], bool)) == 0.75
    # a tie counts one half: positive 0.5 vs negatives 0.5, 0.2 -> (0.5 + 1) / 2
    assert roc_auc(np.array([0.5, 0.5, 0.2]), np.array([1, 0, 0], bool)) == 0.75
    assert roc_auc(np.array([0.1, 0.2]), np.array([1, 0], bool)) == 0.0
    with pytest.raises(ConfigError, match="needs positives and negatives, got 2 and 0"):
        roc_auc(np.array([0.1, 0.2]), np.array([1, 1], bool))


def test_four_view_top1_by_hand():
    scores = np.array(
        [
            [0.9, 0.1, 0.2, 0.3],  # shown view 0 is best: 1
            [0.5, 0.5, 0.1, 0.1],  # shown view 1 ties with view 0: 1/2
            [0.1, 0.9, 0.2, 0.3],  # shown view 3, view 1 best: 0
            [0.9, 0.1, 0.2, 0.3],  # two views show it: not counted
            [0.9, 0.1, 0.2, 0.3],  # one view neither: not counted
        ]
    )
    truth = np.array(
        [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1], [1, 1, 0, 0], [1, 0, -1, 0]], dtype=np.int8
    )
    acc, cases = four_view_top1(scores, truth)
    assert cases == 3
    assert acc == pytest.approx(1.5 / 3)
    assert four_view_top1(np.full((2, 4), 0.3), np.array([[1, 0, 0, 0]] * 2))[0] == 0.25
    acc, cases = four_view_top1(scores[:1], np.array([[1, 1, 0, 0]]))
    assert cases == 0 and math.isnan(acc)


def test_best_threshold_maximises_f_beta_by_hand():
    s = np.array([0.9, 0.8, 0.7, 0.6, 0.2])
    y = np.array([1, 1, 0, 1, 0], bool)
    # t=0.9: P1 R1/3 F1 .5; t=0.8: P1 R2/3 F1 .8; t=0.7: P2/3 R2/3 F1 .667; t=0.6: P3/4 R1 F1 6/7
    t, f = best_threshold(s, y, beta=1.0)
    assert (t, f) == (0.6, pytest.approx(6 / 7))
    # F0.5 weighs precision: t=0.8 gives 1.25*1*(2/3)/(0.25+2/3)=0.909 > t=0.6's 0.789
    t, f = best_threshold(s, y, beta=0.5)
    assert (t, f) == (0.8, pytest.approx(1.25 * (2 / 3) / (0.25 + 2 / 3)))
