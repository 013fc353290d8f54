"""The offline run's verification step, as an object: the configured verifier checks each
query's candidates exactly as the online detector does, or (no verifier) nothing is checked.

Both produce the run's closures: one per query whose best match is accepted, where accepted
means verified (with a verifier) and a score reaching ``online.threshold`` (when set) — the
rule the online detector applies, so ``seqlpd run`` and ``seqlpd run --online`` agree.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from seqlpd.config.schema import OnlineParams
from seqlpd.core.dataset import Dataset
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.verifier import Verifier
from seqlpd.pipeline.timing import StageTimer
from seqlpd.types import Closure, MatchResult
from seqlpd.verification.candidates import stride_points, verify_candidates


class Unverified:
    """No verifier: every best match at or above the threshold is a closure, without a pose."""

    candidates_per_query = 1

    def __init__(self, online: OnlineParams) -> None:
        self.threshold = online.threshold

    def apply(self, dataset: Dataset[Any], descriptors: np.ndarray,
              results: list[MatchResult], timer: StageTimer
              ) -> tuple[list[MatchResult], list[Closure]]:
        """The results unchanged, and the closures they give."""
        closures = [Closure(r.query, r.best.index, r.score, True, r.best.reverse)
                    for r in results if r.best is not None and
                    (self.threshold is None or r.score >= self.threshold)]
        return results, closures


class Verified:
    """Each query's best ``verify_top`` candidates go to the verifier, best first, each pair
    as the points a map stores (``online.keep_points``, ``keep_voxel``); a query
    none of whose candidates verifies (or whose score is below the threshold) is rejected:
    its result keeps no candidate and scores ``-inf``."""

    def __init__(self, verifier: Verifier[Any], descriptor: DescriptorExtractor[Any],
                 online: OnlineParams) -> None:
        self.verifier = verifier
        self.descriptor = descriptor
        self.threshold = online.threshold
        self.keep_points = online.keep_points
        self.keep_voxel = online.keep_voxel
        self.candidates_per_query = online.verify_top

    def apply(self, dataset: Dataset[Any], descriptors: np.ndarray,
              results: list[MatchResult], timer: StageTimer
              ) -> tuple[list[MatchResult], list[Closure]]:
        """Verified results and their closures (with relative pose and fitness)."""
        out, closures = [], []
        stored = self._points_of(dataset)
        for r in results:
            if r.best is None or (self.threshold is not None and r.score < self.threshold):
                out.append(MatchResult(r.query, (), -np.inf))
                continue
            with timer.stage("verify"):
                query_points = stored(r.query)
                if query_points is None:  # no map points: the candidates raise, naming why
                    query_points = np.asarray(dataset[r.query].points, dtype=np.float32)
                found = verify_candidates(self.verifier, self.descriptor, query_points,
                                          descriptors[r.query], r.candidates, stored,
                                          lambda i: descriptors[i])
            if found is None:
                out.append(MatchResult(r.query, (), -np.inf))
                continue
            c, v = found
            out.append(MatchResult(r.query, (c,), r.score))
            closures.append(Closure(r.query, c.index, r.score, True, c.reverse,
                                    v.relative_pose, v.fitness))
        return out, closures

    def _points_of(self, dataset: Dataset[Any]) -> Callable[[int], np.ndarray | None]:
        """Frame -> the points the online map would store of it (None: it stores none). A
        query is verified with these too, exactly as online. The last few are remembered,
        since one scan is a candidate of several consecutive queries."""
        if self.keep_points == 0:
            return lambda i: None

        @functools.lru_cache(maxsize=32)
        def stored(i: int) -> np.ndarray:
            points = stride_points(dataset[i].points, self.keep_points, self.keep_voxel)
            points.setflags(write=False)  # shared by every query that fetches it
            return points
        return stored


def make_verification(verifier: Verifier[Any] | None, descriptor: DescriptorExtractor[Any],
                      online: OnlineParams) -> Unverified | Verified:
    """The verification step an assembly asks for."""
    if verifier is None:
        return Unverified(online)
    return Verified(verifier, descriptor, online)
