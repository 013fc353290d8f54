"""The PointNetVLAD place-recognition protocol, and SeqLPD's sequence variant.

Each run has a database and a query set. Queries of run ``n`` are searched in the database
of every other run ``m``; a retrieval is true when it is one of the query's true neighbours
in ``m`` (within 25 m). Recall@N (N = 1..25) and Recall@1% (``max(round(len(db) / 100), 1)``
candidates) are computed per ordered pair ``(m, n)``, ``m != n``, and averaged over the pairs.
Queries without a true neighbour in ``m`` are left out of that pair, as in the original
evaluation.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.data.groundtruth import evaluation_neighbours
from seqlpd.data.pnv import load_pickle
from seqlpd.errors import DataError, InputError

logger = logging.getLogger(__name__)

#: Evaluation sets of the PointNetVLAD benchmark, by the prefix of their pickles.
PNV_SETS: tuple[str, ...] = ("oxford", "university", "residential", "business")


@dataclass(frozen=True)
class EvaluationSets:
    """Per-run database and query entries, with each query's true neighbours per run."""

    name: str
    database: list[list[dict[Any, Any]]]
    queries: list[list[dict[Any, Any]]]
    true_neighbours: list[list[dict[int, np.ndarray]]]
    """``true_neighbours[n][i][m]``: database indices of run ``m`` near query ``i`` of run ``n``."""

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return len(self.database)

    @property
    def n_queries(self) -> int:
        """Total number of queries over all runs."""
        return sum(len(q) for q in self.queries)

    @property
    def n_database(self) -> int:
        """Total number of database submaps over all runs."""
        return sum(len(d) for d in self.database)


def _runs(obj: Any, path: Path, need_neighbours: bool) -> list[list[dict[Any, Any]]]:
    if not isinstance(obj, list) or not all(isinstance(r, dict) for r in obj):
        raise DataError(f"{path}: expected a list (one per run) of dicts, got "
                        f"{type(obj).__name__}")
    runs = []
    for r, run in enumerate(obj):
        keys = sorted(run)
        if keys != list(range(len(run))):
            raise DataError(f"{path}: run {r} is not indexed 0..{len(run) - 1}")
        entries = []
        for i in keys:
            e = run[i]
            if not isinstance(e, dict) or not {"query", "northing", "easting"} <= set(e):
                raise DataError(f"{path}: run {r} entry {i} lacks query/northing/easting")
            if need_neighbours and not any(isinstance(k, int) for k in e):
                raise DataError(f"{path}: run {r} entry {i} has no per-run true neighbours")
            entries.append(e)
        runs.append(entries)
    return runs


def load_evaluation_sets(database_pickle: str | os.PathLike[str],
                         query_pickle: str | os.PathLike[str],
                         name: str | None = None) -> EvaluationSets:
    """Load a PointNetVLAD ``*_evaluation_database`` / ``*_evaluation_query`` pickle pair."""
    db_path, q_path = Path(database_pickle), Path(query_pickle)
    db = _runs(load_pickle(db_path), db_path, need_neighbours=False)
    q = _runs(load_pickle(q_path), q_path, need_neighbours=True)
    if len(db) != len(q):
        raise DataError(f"{q_path}: {len(q)} query runs but {db_path} has {len(db)} runs")
    truth = []
    for n, run in enumerate(q):
        per = []
        for i, e in enumerate(run):
            nb = {m: np.asarray(e[m], dtype=np.int64) for m in range(len(db)) if m in e}
            for m, idx in nb.items():
                if idx.size and (idx.min() < 0 or idx.max() >= len(db[m])):
                    raise DataError(f"{q_path}: query {i} of run {n} names database entry "
                                    f"{int(idx.max())} of run {m}, which has {len(db[m])}")
            per.append(nb)
        truth.append(per)
    return EvaluationSets(name or db_path.name.split("_evaluation")[0], db, q, truth)


def load_pnv_set(folder: str | os.PathLike[str], name: str) -> EvaluationSets:
    """Load the ``name`` evaluation set (oxford, university, residential, business)."""
    f = Path(folder)
    return load_evaluation_sets(f / f"{name}_evaluation_database.pickle",
                                f / f"{name}_evaluation_query.pickle", name)


def sets_from_positions(database_positions: list[np.ndarray],
                        query_positions: list[np.ndarray], radius: float = 25.0,
                        name: str = "positions") -> EvaluationSets:
    """Build evaluation sets (e.g. of simulated runs) from per-run ground-plane positions."""
    if len(database_positions) != len(query_positions) or len(database_positions) < 2:
        raise InputError("need the same number (>= 2) of database and query runs")

    def entries(p: np.ndarray) -> list[dict[Any, Any]]:
        return [{"query": str(i), "northing": float(x), "easting": float(y)}
                for i, (x, y) in enumerate(np.asarray(p)[:, :2])]
    truth: list[list[dict[int, np.ndarray]]] = [[{} for _ in q] for q in query_positions]
    for n, q in enumerate(query_positions):
        for m, db in enumerate(database_positions):
            if m != n:
                for i, nb in enumerate(evaluation_neighbours(db, q, radius)):
                    truth[n][i][m] = nb
    return EvaluationSets(name, [entries(d) for d in database_positions],
                          [entries(q) for q in query_positions], truth)


@dataclass(frozen=True)
class RecallResult:
    """Recall figures in percent, averaged over the ordered run pairs evaluated."""

    recall: np.ndarray
    """Recall@N for N = 1..len(recall)."""
    recall_1pct: float
    n_pairs: int
    n_evaluated: int
    """Queries evaluated, summed over pairs."""
    metric: str = "pointnetvlad"
    per_pair: dict[tuple[int, int], float] = field(default_factory=dict)
    """Recall@1 of each (database run, query run) pair."""

    @property
    def recall_at_1(self) -> float:
        """Recall@1 in percent."""
        return float(self.recall[0])


def _check_descriptors(sets: EvaluationSets, db: list[np.ndarray],
                       q: list[np.ndarray]) -> None:
    if len(db) != sets.n_runs or len(q) != sets.n_runs:
        raise InputError(f"{sets.name}: {sets.n_runs} runs, got {len(db)} database and {len(q)} "
                         f"query descriptor arrays")
    for r in range(sets.n_runs):
        for what, arr, want in (("database", db[r], len(sets.database[r])),
                                ("query", q[r], len(sets.queries[r]))):
            if arr.ndim != 2 or arr.shape[0] != want or not np.isfinite(arr).all():
                raise InputError(f"{sets.name}: run {r} {what} descriptors have shape "
                                 f"{arr.shape}; expected ({want}, D) and finite")


def _ranked(db: np.ndarray, q: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` nearest database descriptors (squared L2) of each query."""
    d = (q * q).sum(1)[:, None] - 2.0 * q @ db.T + (db * db).sum(1)[None, :]
    k = min(k, db.shape[0])
    part = np.argpartition(d, k - 1, axis=1)[:, :k]
    order = np.take_along_axis(d, part, axis=1).argsort(axis=1, kind="stable")
    return np.take_along_axis(part, order, axis=1)


def _hits(ranked: np.ndarray, truth: list[np.ndarray], n_db: int) -> np.ndarray:
    """``hits[i, j]``: whether the ``j``-th retrieval of query ``i`` is a true neighbour."""
    mask = np.zeros((len(truth), n_db), dtype=bool)
    rows = np.repeat(np.arange(len(truth)), [t.size for t in truth])
    if rows.size:
        mask[rows, np.concatenate(truth)] = True
    return np.take_along_axis(mask, ranked, axis=1)


def evaluate_recall(sets: EvaluationSets, database_descriptors: list[np.ndarray],
                    query_descriptors: list[np.ndarray], n_max: int = 25) -> RecallResult:
    """The PointNetVLAD protocol: Recall@1..n_max and Recall@1%, averaged over run pairs."""
    db_d = [np.asarray(d, dtype=np.float64) for d in database_descriptors]
    q_d = [np.asarray(d, dtype=np.float64) for d in query_descriptors]
    _check_descriptors(sets, db_d, q_d)
    recalls, one_pct, per_pair, total = [], [], {}, 0
    for m in range(sets.n_runs):
        thresh = max(round(len(db_d[m]) / 100.0), 1)
        for n in range(sets.n_runs):
            if m == n:
                continue
            idx = [i for i, t in enumerate(sets.true_neighbours[n]) if t.get(m, np.empty(0)).size]
            if not idx:
                logger.info("%s: no query of run %d has a neighbour in run %d; pair skipped",
                            sets.name, n, m)
                continue
            ranked = _ranked(db_d[m], q_d[n][idx], max(n_max, thresh))
            hits = _hits(ranked, [sets.true_neighbours[n][i][m] for i in idx], len(db_d[m]))
            first = np.cumsum(hits[:, :n_max], axis=1) > 0
            rec = np.zeros(n_max)
            rec[: first.shape[1]] = first.mean(axis=0) * 100.0
            rec[first.shape[1]:] = rec[first.shape[1] - 1]
            recalls.append(rec)
            one_pct.append(hits[:, :thresh].any(axis=1).mean() * 100.0)
            per_pair[(m, n)] = float(rec[0])
            total += len(idx)
    if not recalls:
        raise InputError(f"{sets.name}: no query has a true neighbour in another run")
    return RecallResult(np.mean(recalls, axis=0), float(np.mean(one_pct)), len(recalls), total,
                        "pointnetvlad", per_pair)


def evaluate_sequence_recall(sets: EvaluationSets, database_descriptors: list[np.ndarray],
                             query_descriptors: list[np.ndarray], *, window: int = 5,
                             min_correct: int = 4, top_n: int = 1) -> RecallResult:
    """SeqLPD's variant (not the PointNetVLAD protocol): ``window`` consecutive queries of
    a run are matched, each by its top ``top_n`` retrievals; a window succeeds when at least
    ``min_correct`` of them (more than 3 of 5 by default) are correct.

    Only windows whose queries all have a true neighbour in the database run count.
    ``recall`` holds the single figure; ``recall_1pct`` repeats it with 1% candidates.
    """
    if not 1 <= min_correct <= window:
        raise InputError(f"need 1 <= min_correct <= window (got {min_correct}, {window})")
    db_d = [np.asarray(d, dtype=np.float64) for d in database_descriptors]
    q_d = [np.asarray(d, dtype=np.float64) for d in query_descriptors]
    _check_descriptors(sets, db_d, q_d)
    rec, one, per_pair, total = [], [], {}, 0
    for m in range(sets.n_runs):
        thresh = max(round(len(db_d[m]) / 100.0), 1)
        for n in range(sets.n_runs):
            if m == n or len(q_d[n]) < window:
                continue
            truth = [t.get(m, np.empty(0, np.int64)) for t in sets.true_neighbours[n]]
            has = np.array([t.size > 0 for t in truth])
            ranked = _hits(_ranked(db_d[m], q_d[n], max(top_n, thresh)), truth, len(db_d[m]))
            ok_n = ranked[:, :top_n].any(axis=1)
            ok_1 = ranked[:, :thresh].any(axis=1)
            kernel = np.ones(window, dtype=int)
            full = np.convolve(has.astype(int), kernel, "valid") == window
            if not full.any():
                continue
            win_n = np.convolve(ok_n.astype(int), kernel, "valid")[full] >= min_correct
            win_1 = np.convolve(ok_1.astype(int), kernel, "valid")[full] >= min_correct
            rec.append(win_n.mean() * 100.0)
            one.append(win_1.mean() * 100.0)
            per_pair[(m, n)] = float(rec[-1])
            total += int(full.sum())
    if not rec:
        raise InputError(f"{sets.name}: no run has {window} consecutive queries with true "
                         f"neighbours in another run")
    return RecallResult(np.array([np.mean(rec)]), float(np.mean(one)), len(rec), total,
                        f"seqlpd_window{window}_min{min_correct}_top{top_n}", per_pair)
