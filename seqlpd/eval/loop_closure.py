"""The loop-closure protocol: precision-recall over the decision score.

Each query frame contributes its best match and score. A query is a positive when the
ground truth holds a loop for it; its detection is a true positive when the matched frame is
one of its true loop partners. Thresholding the score sweeps the curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PRCurve:
    """Precision and recall at each distinct score threshold, highest threshold first."""

    threshold: np.ndarray
    precision: np.ndarray
    recall: np.ndarray

    @property
    def f1(self) -> np.ndarray:
        """F1 at each threshold."""
        s = self.precision + self.recall
        return np.where(s > 0, 2 * self.precision * self.recall / np.where(s > 0, s, 1), 0.0)


@dataclass(frozen=True)
class LoopMetrics:
    """Summary figures of the loop-closure protocol."""

    max_f1: float
    recall_at_100_precision: float
    average_precision: float
    threshold_at_max_f1: float
    n_queries: int
    n_true_loops: int
    n_true_positives_at_max_f1: int

    def to_dict(self) -> dict[str, float | int]:
        """JSON-friendly view."""
        return dict(self.__dict__)


def pr_curve(scores: np.ndarray, correct: np.ndarray, n_positive: int) -> PRCurve:
    """Precision-recall from per-query scores and whether each best match is correct.

    Queries with tied scores enter the curve together, so no ordering among ties is
    invented. ``-inf`` scores (no candidate) are never accepted.
    """
    scores = np.asarray(scores, dtype=np.float64)
    correct = np.asarray(correct, dtype=bool)
    keep = np.isfinite(scores) | (scores > 0)
    s, c = scores[keep], correct[keep]
    order = np.argsort(-s, kind="stable")
    s, c = s[order], c[order]
    tp = np.cumsum(c)
    fp = np.cumsum(~c)
    last = np.r_[s[1:] != s[:-1], True] if s.size else np.zeros(0, bool)
    tp, fp, thr = tp[last], fp[last], s[last]
    precision = tp / np.maximum(tp + fp, 1)
    recall = tp / max(n_positive, 1)
    return PRCurve(thr, precision, recall)


def summarise(curve: PRCurve, *, n_queries: int, n_positive: int) -> LoopMetrics:
    """Max F1, recall at 100% precision and average precision of a curve."""
    if curve.threshold.size == 0:
        return LoopMetrics(0.0, 0.0, 0.0, float("nan"), n_queries, n_positive, 0)
    f1 = curve.f1
    b = int(np.argmax(f1))
    perfect = curve.precision >= 1.0
    r100 = float(curve.recall[perfect].max()) if perfect.any() else 0.0
    dr = np.diff(np.r_[0.0, curve.recall])
    ap = float((dr * curve.precision).sum())
    tp_best = round(curve.recall[b] * n_positive)
    return LoopMetrics(float(f1[b]), r100, ap, float(curve.threshold[b]), n_queries, n_positive,
                       tp_best)


def evaluate_closures(queries: np.ndarray, matches: np.ndarray, scores: np.ndarray,
                      is_match: np.ndarray, has_loop: np.ndarray) -> tuple[PRCurve, LoopMetrics]:
    """Curve and metrics for best matches ``matches[i]`` of ``queries[i]``.

    ``is_match[i]`` says whether that pair is a true loop; ``has_loop[i]`` whether query ``i``
    has any true loop partner in its allowed database.
    """
    correct = np.asarray(is_match, bool) & (np.asarray(matches) >= 0)
    n_pos = int(np.asarray(has_loop, bool).sum())
    curve = pr_curve(scores, correct, n_pos)
    return curve, summarise(curve, n_queries=len(queries), n_positive=n_pos)
