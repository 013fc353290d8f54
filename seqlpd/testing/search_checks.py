"""Conformance checks for clusterers, matchers, datasets and verifiers."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np

from seqlpd.core import Clusterer, Dataset, Matcher, Verifier
from seqlpd.errors import InputError
from seqlpd.testing.results import CheckResult, Outcome, run_check
from seqlpd.testing.synthetic import blobs, drive, street_cloud
from seqlpd.types import Frame, MatchResult

#: Exclusion window the matcher checks set, when the matcher has such a parameter.
EXCLUDE = 10


def clusterer_checks(cl: Clusterer) -> list[CheckResult]:
    """Labels cover every point and each super keyframe belongs to its own cluster."""
    name = cl.name or type(cl).__name__
    x, _ = blobs()
    state: dict[str, Any] = {}

    def fit() -> Outcome:
        res = cl.fit(x)
        state["res"] = res
        labels, k = np.asarray(res.labels), res.n_clusters
        assert labels.shape == (len(x),), f"expected {len(x)} labels, got shape {labels.shape}"
        assert res.centres.shape == (k, x.shape[1]), \
            f"expected centres of shape ({k}, {x.shape[1]}), got {res.centres.shape}"
        assert np.isfinite(res.centres).all(), "centres contain NaN or inf"
        return "pass", f"{k} clusters for 6 synthetic groups", float(k)

    def labelled() -> Outcome:
        res = state.get("res") or cl.fit(x)
        labels = np.asarray(res.labels)
        bad = np.flatnonzero((labels < 0) | (labels >= res.n_clusters))
        assert bad.size == 0, (f"{bad.size} points have no valid label (e.g. point {bad[0]} "
                               f"labelled {labels[bad[0]]}; valid: 0..{res.n_clusters - 1})")
        empty = sorted(set(range(res.n_clusters)) - set(labels.tolist()))
        assert not empty, f"clusters {empty[:5]} have no members"
        return "pass", "every point has a label in 0..K-1; no empty cluster", None

    def super_keyframes() -> Outcome:
        res = state.get("res") or cl.fit(x)
        skf, labels = np.asarray(res.super_keyframes), np.asarray(res.labels)
        assert skf.shape == (res.n_clusters,), \
            f"expected one super keyframe per cluster ({res.n_clusters}), got shape {skf.shape}"
        wrong = [k for k, i in enumerate(skf) if labels[i] != k]
        assert not wrong, (f"super keyframe of cluster {wrong[0]} is frame {skf[wrong[0]]}, "
                           f"which belongs to cluster {labels[skf[wrong[0]]]}")
        return "pass", "each super keyframe is a member of its cluster", None

    def empty_input() -> Outcome:
        if "res" not in state:
            cl.fit(x)  # an InputError below only counts if a normal batch is accepted
        try:
            cl.fit(np.zeros((0, x.shape[1]), dtype=np.float32))
        except InputError:
            return "pass", "an empty batch is rejected with InputError", None
        raise AssertionError("an empty descriptor batch was accepted; expected InputError")

    def cap() -> Outcome:
        res = state.get("res") or cl.fit(x)
        d = cl.distance_cap(x, res)
        assert isinstance(d, float) and np.isfinite(d) and d >= 0, \
            f"distance_cap must be a finite float >= 0, got {d!r}"
        return "pass", f"distance cap D = {d:.4g}", d

    checks = [("fit", fit), ("every_point_labelled", labelled),
              ("super_keyframes_are_members", super_keyframes), ("empty_input", empty_input),
              ("distance_cap", cap)]
    return [run_check(name, c, fn) for c, fn in checks]


def exclusion_param(cls: type[Matcher]) -> str | None:
    """The matcher's integer parameter that excludes recent frames (by name), if any."""
    for key, field in cls.Params.model_fields.items():
        if "exclu" in key and field.annotation is int:
            return key
    return None


def matcher_checks(m: Matcher, factory: Callable[..., Matcher]) -> list[CheckResult]:
    """Sorted candidates, recent frames excluded, restriction obeyed, empty database handled.

    ``factory(**overrides)`` builds a fresh matcher with the same parameters plus overrides.
    A matcher that needs a particular descriptor size says so with its ``expected_dim``.
    """
    name = m.name or type(m).__name__
    declared = m.expected_dim
    dim = int(declared or 32)
    db = drive(120, dim)
    window = max(int(m.window), 1)
    excl = exclusion_param(type(m))

    def query_at(i: int) -> np.ndarray:
        return db[max(0, i - window + 1):i + 1]

    def check_result(res: Any, n: int, k: int) -> list[int]:
        assert isinstance(res, MatchResult), f"match returned {type(res).__name__}, not MatchResult"
        idx = [c.index for c in res.candidates]
        assert not np.isnan(res.score), "score is NaN; expected a confidence (-inf if no match)"
        assert np.isfinite(res.score) or not idx, \
            f"score is {res.score} although there are candidates; expected a finite confidence"
        dist = [c.distance for c in res.candidates]
        assert len(idx) <= k, f"asked for k={k} candidates, got {len(idx)}"
        assert all(0 <= i < n for i in idx), f"candidate indices {idx} outside [0, {n})"
        assert len(set(idx)) == len(idx), f"duplicate candidates {idx}"
        assert all(np.isfinite(dist)), f"non-finite candidate distances {dist}"
        assert all(a <= b for a, b in itertools.pairwise(dist)), \
            f"candidates are not sorted best (lowest distance) first: {dist}"
        return idx

    def sorted_candidates() -> Outcome:
        m.fit(db)
        res = m.match(query_at(110), query_index=None, k=5)
        idx = check_result(res, len(db), 5)
        assert idx, "no candidate returned from a 120-frame database with no exclusion"
        return "pass", f"{len(idx)} candidates sorted by distance, score {res.score:.3g}", None

    def recent_excluded() -> Outcome:
        if excl is None:
            return "skip", "no integer parameter named like 'exclude...'", None
        fresh = factory(**{excl: EXCLUDE})
        q = len(db) - 1
        fresh.fit(db)
        idx = check_result(fresh.match(query_at(q), query_index=q, k=5), len(db), 5)
        recent = [i for i in idx if i > q - EXCLUDE]
        assert not recent, (f"with {excl}={EXCLUDE}, query {q} got recent frames {recent} "
                            f"(must be <= {q - EXCLUDE})")
        fresh.fit(db[:5])
        res = fresh.match(query_at(4), query_index=4, k=5)
        check_result(res, 5, 5)
        assert not res.candidates, (f"every frame is within {EXCLUDE} of query 4, but got "
                                    f"{[c.index for c in res.candidates]}")
        return "pass", f"{excl}={EXCLUDE}: no frame newer than q-{EXCLUDE}; all-excluded OK", None

    def limit_obeyed() -> Outcome:
        m.fit(db)
        q = 110
        idx = check_result(m.match(query_at(q), query_index=q, limit=40, k=5), len(db), 5)
        assert idx and max(idx) < 40, f"with limit=40, query {q} got candidates {idx}"
        res = m.match(query_at(q), query_index=q, limit=0, k=5)
        assert not res.candidates and res.score == -np.inf, \
            "limit=0 must give no candidates and score -inf"
        return "pass", "the caller's limit replaces the matcher's own exclusion", None

    def expected_dim() -> Outcome:
        assert declared is None or (isinstance(declared, int) and declared > 0), \
            f"expected_dim must be None or a positive int, got {declared!r}"
        return "pass", f"expected_dim = {declared}", None

    def restricted() -> Outcome:
        m.fit(db)
        allowed = np.arange(0, len(db), 3)
        idx = check_result(m.match(query_at(110), candidates=allowed, k=5), len(db), 5)
        outside = sorted(set(idx) - set(allowed.tolist()))
        assert not outside, f"candidates {outside} are outside the allowed set"
        return "pass", "only allowed candidates returned", None

    def empty_database() -> Outcome:
        fresh = factory()
        fresh.fit(db)  # an InputError below only counts if a normal database is accepted
        try:
            fresh.fit(np.zeros((0, dim), dtype=np.float32))
        except InputError as exc:
            return "pass", f"fit rejects an empty database: {str(exc)[:60]}", None
        res = fresh.match(query_at(window - 1), k=3)
        check_result(res, 0, 3)
        assert not res.candidates, "an empty database produced candidates"
        return "pass", f"empty database: no candidates, score {res.score}", None

    def revisit() -> Outcome:
        m.fit(db)
        res = m.match(query_at(105), query_index=105, k=1)
        best = res.best.index if res.best else None
        hit = best is not None and abs(best - 20) <= 3
        return "info", f"revisit query 105 (of frame 20) matched {best}: " \
                       f"{'found' if hit else 'missed'}", float(hit)

    checks = [("expected_dim", expected_dim), ("sorted_candidates", sorted_candidates),
              ("recent_frames_excluded", recent_excluded), ("limit_obeyed", limit_obeyed),
              ("candidate_restriction", restricted), ("empty_database", empty_database),
              ("synthetic_revisit", revisit)]
    return [run_check(name, c, fn) for c, fn in checks]


def dataset_checks(ds: Dataset) -> list[CheckResult]:
    """Frames are well formed; poses and timestamps, where given, have matching lengths."""
    name = ds.name or type(ds).__name__

    def frames() -> Outcome:
        n = len(ds)
        assert n > 0, "dataset is empty"
        for i in sorted({0, n // 2, n - 1}):
            f = ds[i]
            assert isinstance(f, Frame), f"frame {i} is a {type(f).__name__}, not Frame"
            pts = np.asarray(f.points)
            assert pts.ndim == 2 and pts.shape[1] >= 3 and len(pts) > 0, \
                f"frame {i} points have shape {pts.shape}; expected (N>0, 3 or 4)"
            assert np.isfinite(pts[:, :3]).all(), f"frame {i} has non-finite coordinates"
        return "pass", f"{n} frames; first, middle and last well formed", float(n)

    def poses() -> Outcome:
        p, t = ds.poses, ds.timestamps
        if p is not None:
            assert np.shape(p) == (len(ds), 4, 4), \
                f"poses have shape {np.shape(p)}; expected ({len(ds)}, 4, 4)"
        if t is not None:
            assert np.shape(t) == (len(ds),), f"timestamps have shape {np.shape(t)}"
            assert (np.diff(t) >= 0).all(), "timestamps go backwards"
        return "pass", f"poses {'given' if p is not None else 'absent'}, timestamps " \
                       f"{'given' if t is not None else 'absent'}", None

    def positions() -> Outcome:
        pos = ds.positions
        if pos is None:
            return "pass", "positions absent", None
        shape = np.shape(pos)
        assert len(shape) == 2 and shape[0] == len(ds) and shape[1] in (2, 3), \
            f"positions have shape {shape}; expected ({len(ds)}, 2) or ({len(ds)}, 3)"
        assert np.isfinite(pos).all(), "positions hold NaN or inf"
        return "pass", f"positions {shape}", None

    return [run_check(name, "frames", frames), run_check(name, "poses_timestamps", poses),
            run_check(name, "positions", positions)]


def verifier_checks(v: Verifier) -> list[CheckResult]:
    """A scan registered onto itself is accepted with a near-identity pose."""
    name = v.name or type(v).__name__

    def self_registration() -> Outcome:
        cloud = street_cloud(4096)[:, :3]
        try:
            out = v.verify(cloud, cloud.copy())
        except ImportError as exc:
            return "skip", f"backend missing: {exc}", None
        assert out.accepted, f"a scan was rejected against itself (fitness {out.fitness})"
        if out.relative_pose is not None:
            err = float(np.abs(np.asarray(out.relative_pose) - np.eye(4)).max())
            assert err < 0.05, f"self-registration pose is off identity by {err:.3g}"
        return "pass", f"accepted, fitness {out.fitness:.3g}", out.fitness

    return [run_check(name, "self_registration", self_registration)]
