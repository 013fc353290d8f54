"""Scoring a run against ground truth from poses (or, without poses, a no-op)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seqlpd.config.schema import EvaluationConfig
from seqlpd.core.dataset import Dataset
from seqlpd.eval.loop_closure import PRCurve, evaluate_closures
from seqlpd.eval.poses import pose_metrics
from seqlpd.types import Closure

logger = logging.getLogger(__name__)


@dataclass
class Evaluation:
    """What the evaluator found; empty when the dataset has no poses."""

    metrics: dict[str, Any] = field(default_factory=dict)
    curve: PRCurve | None = None
    correct: np.ndarray | None = None
    true_pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))


class NoGroundTruth:
    """Used when the dataset has no poses: closures are written, nothing is scored."""

    def evaluate(self, queries: np.ndarray, matches: np.ndarray, scores: np.ndarray,
                 closures: Sequence[Closure] = ()) -> Evaluation:
        """Return an empty evaluation."""
        logger.warning("the dataset has no poses: closures are written but not scored")
        return Evaluation(metrics={"n_queries": len(queries)})


class PoseGroundTruth:
    """Loop ground truth from poses: within ``radius`` metres and at least a gap apart."""

    def __init__(self, dataset: Dataset, cfg: EvaluationConfig) -> None:
        from seqlpd.data.groundtruth import loop_ground_truth

        assert dataset.poses is not None
        self.poses = np.asarray(dataset.poses)
        self.cfg = cfg
        self.gt = loop_ground_truth(dataset.poses, radius=cfg.radius,
                                    min_gap_frames=cfg.min_gap_frames,
                                    min_gap_seconds=cfg.min_gap_seconds,
                                    timestamps=dataset.timestamps)

    def evaluate(self, queries: np.ndarray, matches: np.ndarray, scores: np.ndarray,
                 closures: Sequence[Closure] = ()) -> Evaluation:
        """Precision-recall of the best match of each query; for closures that carry a
        relative pose, pose precision and recall as well."""
        ok = matches >= 0
        correct = np.zeros(len(queries), dtype=bool)
        correct[ok] = self.gt.is_match(queries[ok], matches[ok])
        curve, m = evaluate_closures(queries, matches, scores, correct,
                                     self.gt.query_has_loop[queries])
        metrics: dict[str, Any] = m.to_dict()
        metrics["n_loop_pairs"] = len(self.gt.pairs)
        metrics["n_reverse_loop_queries"] = int(np.unique(self.gt.pairs[self.gt.reverse, 0]).size)
        metrics["by_direction"] = self._by_direction(queries, matches, scores, correct)
        if any(c.relative_pose is not None for c in closures):
            place_ok = self.gt.is_match(np.array([c.query for c in closures], np.int64),
                                        np.array([c.match for c in closures], np.int64))
            metrics["pose"] = pose_metrics(closures, self.poses, self.gt.query_has_loop,
                                           place_ok, translation_m=self.cfg.pose_translation_m,
                                           rotation_deg=self.cfg.pose_rotation_deg)
        return Evaluation(metrics, curve, correct, np.asarray(self.gt.pairs))

    def _by_direction(self, queries: np.ndarray, matches: np.ndarray, scores: np.ndarray,
                      correct: np.ndarray) -> dict[str, dict[str, float | int]]:
        """Max F1 and recall at 100% precision over the loop queries of one direction (a
        query with any reverse true pair counts as reverse) and every query without a loop,
        so a matcher's trade between the two kinds of revisit shows."""
        has_loop = self.gt.query_has_loop[queries]
        reverse = np.zeros(len(self.gt.query_has_loop), bool)
        reverse[self.gt.pairs[self.gt.reverse, 0]] = True
        out: dict[str, dict[str, float | int]] = {}
        for name, loops in (("same", has_loop & ~reverse[queries]),
                            ("reverse", has_loop & reverse[queries])):
            keep = loops | ~has_loop
            _, m = evaluate_closures(queries[keep], matches[keep], scores[keep], correct[keep],
                                     loops[keep])
            out[name] = {"max_f1": m.max_f1, "recall_at_100_precision": m.recall_at_100_precision,
                         "n_loop_queries": int(loops.sum())}
        return out


def make_evaluator(dataset: Dataset, cfg: EvaluationConfig) -> NoGroundTruth | PoseGroundTruth:
    """The evaluator the dataset allows."""
    return PoseGroundTruth(dataset, cfg) if dataset.poses is not None else NoGroundTruth()
