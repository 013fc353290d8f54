"""Precision-recall, max F1, recall at 100% precision and AP on hand-made cases."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.eval.loop_closure import evaluate_closures


def test_metrics_of_a_hand_computed_case() -> None:
    q = np.arange(6)
    m = np.array([0, 0, 0, 0, 0, -1])
    scores = np.array([0.9, 0.8, 0.7, 0.6, 0.5, -np.inf])
    correct = np.array([True, True, False, True, False, False])
    has_loop = np.array([True, True, True, True, False, True])  # 5 positives
    curve, met = evaluate_closures(q, m, scores, correct, has_loop)
    assert met.n_true_loops == 5
    assert met.recall_at_100_precision == pytest.approx(2 / 5)
    # thresholds: P = 1, 1, 2/3, 3/4, 3/5 ; R = .2, .4, .4, .6, .6
    f1 = [2 * p * r / (p + r) for p, r in [(1, .2), (1, .4), (2 / 3, .4), (.75, .6), (.6, .6)]]
    assert met.max_f1 == pytest.approx(max(f1))
    assert met.average_precision == pytest.approx(0.2 * 1 + 0.2 * 1 + 0.2 * 0.75)
    assert len(curve.threshold) == 5


def test_tied_scores_enter_together() -> None:
    q = np.arange(4)
    scores = np.array([1.0, 1.0, 0.5, 0.5])
    correct = np.array([True, False, True, True])
    _, met = evaluate_closures(q, q, scores, correct, np.ones(4, bool))
    assert met.recall_at_100_precision == 0.0
