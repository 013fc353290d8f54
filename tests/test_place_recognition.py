"""The PointNetVLAD protocol, its set loaders on the real pickles, and SeqLPD's variant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import DataError, InputError
from seqlpd.eval.place_recognition import (
    EvaluationSets,
    evaluate_recall,
    evaluate_sequence_recall,
    load_pnv_set,
    sets_from_positions,
)

PNV = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxford_pnv"


def _tiny() -> EvaluationSets:
    """Three runs along the same 1 km road, sampled every 10 m with jitter."""
    rng = np.random.default_rng(0)
    runs = [np.c_[np.arange(0, 1000, 10.0) + rng.uniform(-3, 3, 100), np.zeros(100)]
            for _ in range(3)]
    return sets_from_positions(runs, runs, radius=25.0, name="tiny")


def _descriptors(sets: EvaluationSets, noise: float, seed: int = 0
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Descriptors that encode position: a smooth code of northing plus noise."""
    rng = np.random.default_rng(seed)
    freqs = np.linspace(0.001, 0.05, 16)

    def code(run: list[dict[str, float]]) -> np.ndarray:
        x = np.array([e["northing"] for e in run])[:, None]
        return np.c_[np.sin(x * freqs), np.cos(x * freqs)] + noise * rng.normal(size=(len(x), 32))

    return [code(r) for r in sets.database], [code(r) for r in sets.queries]


def test_perfect_descriptors_give_full_recall() -> None:
    sets = _tiny()
    db, q = _descriptors(sets, noise=0.0)
    res = evaluate_recall(sets, db, q)
    assert res.n_pairs == 6  # every ordered pair of different runs
    assert res.recall.shape == (25,) and res.recall_at_1 == pytest.approx(100.0)
    assert res.recall_1pct == pytest.approx(100.0)


def test_random_descriptors_give_chance_recall() -> None:
    sets = _tiny()
    rng = np.random.default_rng(1)
    db = [rng.normal(size=(100, 32)) for _ in range(3)]
    q = [rng.normal(size=(100, 32)) for _ in range(3)]
    res = evaluate_recall(sets, db, q)
    # each query has about 5 true neighbours among 100: chance Recall@1 is ~5%
    assert res.recall_at_1 < 15.0
    assert np.all(np.diff(res.recall) >= 0) and res.recall[-1] > res.recall[0]


def test_recall_counts_by_hand() -> None:
    """Two runs of two places; one query of run 1 retrieves the wrong place."""
    def entries(n: int) -> list[dict[str, object]]:
        return [{"query": str(i), "northing": 0.0, "easting": 0.0} for i in range(n)]
    truth = [[{1: np.array([0])}, {1: np.array([1])}], [{0: np.array([0])}, {0: np.array([1])}]]
    sets = EvaluationSets("hand", [entries(2), entries(2)], [entries(2), entries(2)], truth)
    db = [np.array([[0.0], [10.0]]), np.array([[0.0], [10.0]])]
    q = [np.array([[0.1], [9.9]]), np.array([[0.1], [4.0]])]  # run 1 query 1 is nearer place 0
    res = evaluate_recall(sets, db, q, n_max=2)
    # pair (db 0, q 1): 1 of 2 at rank 1, 2 of 2 by rank 2; pair (db 1, q 0): 2 of 2
    np.testing.assert_allclose(res.recall, [75.0, 100.0])
    assert res.per_pair == {(0, 1): 50.0, (1, 0): 100.0}
    assert res.recall_1pct == pytest.approx(75.0)  # max(round(2/100), 1) = 1 candidate


def test_descriptor_shape_errors() -> None:
    sets = _tiny()
    db, q = _descriptors(sets, 0.0)
    with pytest.raises(InputError, match=r"run 1 query descriptors have shape \(99, 32\)"):
        evaluate_recall(sets, db, [q[0], q[1][:99], q[2]])


def test_sequence_variant_is_labelled_and_stricter() -> None:
    sets = _tiny()
    db, q = _descriptors(sets, noise=0.6, seed=2)
    single = evaluate_recall(sets, db, q)
    seq = evaluate_sequence_recall(sets, db, q)
    assert seq.metric.startswith("seqlpd_window5_min4")
    assert 0.0 < seq.recall_at_1 < 100.0 and 0.0 < single.recall_at_1 < 100.0
    perfect = evaluate_sequence_recall(sets, *_descriptors(sets, 0.0))
    assert perfect.recall_at_1 == pytest.approx(100.0)
    with pytest.raises(InputError, match="min_correct"):
        evaluate_sequence_recall(sets, db, q, window=3, min_correct=4)


def _real(name: str) -> EvaluationSets:
    if not PNV.is_dir():
        pytest.skip(f"real data not found at {PNV}")
    return load_pnv_set(PNV, name)


@pytest.mark.parametrize(("name", "runs", "queries", "database"),
                         [("oxford", 23, 3030, 9492), ("business", 5, 991, 991),
                          ("residential", 5, 372, 1579)])
def test_real_set_sizes(name: str, runs: int, queries: int, database: int) -> None:
    sets = _real(name)
    assert (sets.n_runs, sets.n_queries, sets.n_database) == (runs, queries, database)
    # true neighbours point into other runs only, and within each run's database
    for n, run in enumerate(sets.true_neighbours):
        for nb in run:
            assert n not in nb
            for m, idx in nb.items():
                assert idx.size == 0 or idx.max() < len(sets.database[m])


def test_real_oxford_protocol_with_position_descriptors() -> None:
    """Descriptors made of the submaps' own positions must retrieve true neighbours."""
    sets = _real("oxford")
    def pos(run: list[dict[str, object]]) -> np.ndarray:
        return np.array([[e["northing"], e["easting"]] for e in run], dtype=float)
    res = evaluate_recall(sets, [pos(r) for r in sets.database], [pos(r) for r in sets.queries])
    assert res.n_pairs == 23 * 22
    assert res.recall_at_1 > 95.0 and res.recall_1pct > 95.0


def test_bad_pickle_structure(tmp_path: Path) -> None:
    import pickle

    (tmp_path / "x_evaluation_database.pickle").write_bytes(pickle.dumps({"a": 1}))
    (tmp_path / "x_evaluation_query.pickle").write_bytes(pickle.dumps([]))
    with pytest.raises(DataError, match=r"x_evaluation_database\.pickle: expected a list"):
        load_pnv_set(tmp_path, "x")
