"""One bad frame must not end loop closure, and a map file is checked whole (issue 14).

A stream with 1% unusable frames (NaN descriptors, empty or all-NaN clouds) and 1% frames on
which the descriptor plugin crashes gives exactly the closures of a stream without them; a
process loading the map while another saves after every frame always sees a consistent map.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from seqlpd.core import DescriptorExtractor, Params
from seqlpd.errors import DataError, InputError, SeqlpdError
from seqlpd.online import LoopDetector
from seqlpd.plugins.registry import build
from tests.online_helpers import DIM, M2DP_64, MATCHER, stream

# ---- a stream with bad frames ------------------------------------------------------------


class Lookup(DescriptorExtractor[Params]):
    """A plugin-like descriptor, registered nowhere: a cloud carries the index of its place
    in ``points[0, 0]`` and is described by that row of ``table``. Rows in ``crash`` make
    ``_describe`` raise (a plugin's own failure); rows in ``nan`` come out NaN."""

    name: ClassVar[str] = "test_lookup"
    min_points: ClassVar[int] = 1

    def __init__(self, table: np.ndarray) -> None:
        super().__init__()
        self.table = table
        self.crash: set[int] = set()
        self.nan: set[int] = set()

    @property
    def dim(self) -> int:
        return DIM

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        out = []
        for c in clouds:
            row = round(float(c[0, 0]))
            if row in self.crash:
                raise RuntimeError(f"plugin backend crashed on cloud {row}")
            out.append(np.full(DIM, np.nan, np.float32) if row in self.nan else self.table[row])
        return np.asarray(out, dtype=np.float32)


def _lookup_detector(table: np.ndarray) -> LoopDetector:
    clusterer = build("clusterer", "canopy")
    return LoopDetector(Lookup(table), build("matcher", "seqslam", **MATCHER),
                        clusterer=clusterer, top_clusters=2, min_cluster_frames=100,
                        recluster_every=300, recluster="sync")


def _cloud(base: np.ndarray, row: int) -> np.ndarray:
    pts = base.copy()
    pts[0, 0] = row
    return pts


def _state(det: LoopDetector) -> tuple[Any, ...]:
    """Everything a frame could change: map rows, counters, closures, cluster labels."""
    m = det.map
    labels = None
    if det.clusters is not None and det.clusters.state is not None:
        labels = det.clusters.state.labels.copy()
    return (len(m), m.descriptors.copy(), m.frames.copy(), m.timestamps.copy(),
            dict(vars(det.stats)), list(det.closures), det._last_ts, labels)


def _same_state(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    def eq(x: Any, y: Any) -> bool:
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            return x is not None and y is not None and np.array_equal(x, y, equal_nan=True)
        return bool(x == y)

    return all(eq(x, y) for x, y in zip(a, b, strict=True))


def test_bad_frames_are_rejected_and_good_closures_unchanged() -> None:
    _, table = stream(n_lap=327)
    n_good, n_total = 980, 1000
    rng = np.random.default_rng(3)
    base = rng.normal(scale=10.0, size=(150, 3)).astype(np.float32)
    # 20 bad positions among 1,000 calls, none in the first 20 (so clusters and closures exist
    # around most of them)
    bad_at = sorted(rng.choice(np.arange(20, n_total), size=20, replace=False).tolist())
    kinds = (["nan_descriptor"] * 3 + ["nan_from_plugin"] * 2 + ["empty_cloud"] * 3
             + ["nan_cloud"] * 2 + ["plugin_crash"] * 10)
    kind_at = dict(zip(bad_at, rng.permutation(kinds).tolist(), strict=True))

    # the clean run: the 980 good frames only, odd ones through add_descriptor
    clean = _lookup_detector(table)
    for k in range(n_good):
        if k % 2:
            clean.add_descriptor(table[k], timestamp=0.1 * k)
        else:
            clean.add(_cloud(base, k), timestamp=0.1 * k)

    # the faulty run: the same calls, with the bad frames in between
    det = _lookup_detector(table)
    assert isinstance(det.descriptor, Lookup)
    plugin = det.descriptor
    raised: dict[str, int] = {}
    skipped = dropped = 0
    numbered = 0        # add calls that took a stream frame number
    expected_frames = []  # the stream frame number each good frame gets
    k = 0
    for call in range(n_total):
        kind = kind_at.get(call)
        if kind is None:
            expected_frames.append(numbered)
            numbered += 1
            if k % 2:
                det.add_descriptor(table[k], timestamp=0.1 * k)
            else:
                det.add(_cloud(base, k), timestamp=0.1 * k)
            k += 1
            continue
        before = _state(det)
        ts = 0.1 * k - 0.05  # between its good neighbours
        out: list[Any] | None = None
        if kind == "nan_descriptor":
            bad = table[k].copy()
            bad[int(rng.integers(DIM))] = np.nan
            with pytest.raises(InputError, match="NaN"):
                det.add_descriptor(bad, timestamp=ts)
        elif kind == "nan_from_plugin":
            plugin.nan.add(10_000 + call)
            with pytest.raises(InputError, match=r"test_lookup.*NaN"):
                det.add(_cloud(base, 10_000 + call), timestamp=ts)
        elif kind == "plugin_crash":
            plugin.crash.add(20_000 + call)
            with pytest.raises(RuntimeError, match="plugin backend crashed"):
                det.add(_cloud(base, 20_000 + call), timestamp=ts)
        elif kind == "empty_cloud":
            out = det.add(np.empty((0, 3), np.float32), timestamp=ts)
        else:  # nan_cloud: every point NaN, as a driver reports beams without a return
            cloud = np.full((200, 4), np.nan, np.float32)
            out = det.add(cloud, timestamp=ts)
            dropped += 200
        if out is None:
            raised[kind] = raised.get(kind, 0) + 1
            assert _same_state(_state(det), before), (call, kind)   # nothing changed
        else:
            # skipped and counted: no entry, no closure; only the frame counters move
            assert out == []
            skipped += 1
            numbered += 1
            after = _state(det)
            assert after[0] == before[0] and np.array_equal(after[1], before[1])
            assert after[5] == before[5]
            assert after[4]["frames"] == before[4]["frames"] + 1
            assert after[4]["skipped_few_points"] == before[4]["skipped_few_points"] + 1
    assert k == n_good

    # the counters equal what was injected
    assert raised == {"nan_descriptor": 3, "nan_from_plugin": 2, "plugin_crash": 10}
    assert skipped == 5
    s = det.stats
    assert s.skipped_few_points == 5 and s.dropped_nonfinite_points == dropped == 400
    assert s.inserted == len(det) == n_good and s.frames == n_good + 5
    assert clean.stats.frames == clean.stats.inserted == n_good
    assert clean.stats.skipped_few_points == clean.stats.dropped_nonfinite_points == 0

    # the map holds exactly the good frames, under the stream numbers the calls gave them
    assert np.array_equal(det.map.frames, expected_frames)
    assert np.array_equal(clean.map.frames, np.arange(n_good))
    assert np.array_equal(det.map.descriptors, clean.map.descriptors)
    assert np.array_equal(det.map.timestamps, clean.map.timestamps)
    for k, (a, b) in enumerate(zip(det.map.points, clean.map.points, strict=True)):
        # the scans kept by add (even k); add_descriptor was given none (odd k)
        assert (a is None) == (b is None) == bool(k % 2), k
        if a is not None and b is not None:
            np.testing.assert_array_equal(a, b)
    assert det.clusters is not None and clean.clusters is not None
    assert det.clusters.n_reclusterings == clean.clusters.n_reclusterings == 3
    assert det.clusters.state is not None and clean.clusters.state is not None
    np.testing.assert_array_equal(det.clusters.state.labels, clean.clusters.state.labels)
    np.testing.assert_array_equal(det.clusters.state.centres, clean.clusters.state.centres)

    # and the same closures, exactly: clean frame k is the faulty run's expected_frames[k]
    def renumbered(c: Any) -> tuple[Any, ...]:
        return (expected_frames[c.query], expected_frames[c.match], c.score, c.accepted,
                c.reverse)

    got = [(c.query, c.match, c.score, c.accepted, c.reverse) for c in det.closures]
    assert got == [renumbered(c) for c in clean.closures]
    assert len(got) > 100 and s.closures == clean.stats.closures == len(got)
    # some closures span a bad frame, so the renumbering was exercised
    assert any(expected_frames[c.query] != c.query for c in clean.closures)
    assert issubclass(InputError, SeqlpdError)
    det.close()
    clean.close()


# ---- loads while another process saves ---------------------------------------------------

N_WRITES = 150


def _writer(path: str, first_saved: Any) -> None:
    """Add frames and save after every add (runs in a spawned process)."""
    _, desc = stream(n_lap=N_WRITES // 3)
    det = LoopDetector(build("descriptor", "m2dp", **M2DP_64),
                       build("matcher", "seqslam", **MATCHER),
                       clusterer=build("clusterer", "canopy"), top_clusters=2,
                       min_cluster_frames=40, recluster_every=40, recluster="sync")
    rng = np.random.default_rng(0)
    for i in range(N_WRITES):
        det.add_descriptor(desc[i], timestamp=0.1 * i,
                           points=rng.normal(size=(120, 3)).astype(np.float32))
        det.save(path)
        if i == 0:
            first_saved.set()
    det.close()


def test_another_process_loading_while_one_saves_sees_consistent_maps(tmp_path: Path) -> None:
    path = tmp_path / "live.sqlite"
    ctx = mp.get_context("spawn")
    first_saved = ctx.Event()
    proc = ctx.Process(target=_writer, args=(str(path), first_saved), daemon=True)
    proc.start()
    loads: list[tuple[int, np.ndarray, list[Any], int]] = []
    last = 0
    try:
        deadline = time.monotonic() + 60
        while proc.is_alive():
            assert time.monotonic() < deadline, "the writer did not finish in 60 s"
            saved = first_saved.is_set()  # read before the load: then a save has committed
            try:
                back = LoopDetector.load(path)
            except DataError as exc:
                # before the first save has committed, the only error is that there is no
                # file yet: the first save appears whole (never a half-made file)
                if saved or "no such detector database" not in str(exc):
                    raise
                time.sleep(0.002)
                continue
            n = len(back)
            assert back.stats.inserted == n and len(back.map.frames) == n
            assert back.stats.frames == n
            assert all(c.query < n and c.match < c.query for c in back.closures)
            if back.clusters is not None and back.clusters.state is not None:
                assert len(back.clusters.state.labels) == n
            assert n >= last, f"a load saw {n} frames after one saw {last}"
            last = n
            loads.append((n, back.map.descriptors.copy(), list(back.closures),
                          back.stats.closures))
            back.close()
    finally:
        proc.join(30)
        if proc.is_alive():
            proc.kill()
    assert proc.exitcode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["live.sqlite"]  # nothing beside it

    final = LoopDetector.load(path)
    assert len(final) == N_WRITES and final.stats.closures == len(final.closures) > 0
    assert len(loads) > 5, f"only {len(loads)} loads during the writes"
    # each load is the whole state after one save: a prefix of the final map
    for n, desc, closures, n_closures in loads:
        assert n >= 1
        np.testing.assert_array_equal(desc, final.map.descriptors[:n])
        assert closures == [c for c in final.closures if c.query < n]
        assert n_closures == len(closures)
