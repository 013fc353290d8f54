"""Clusters and super keyframes of a growing map, maintained incrementally.

Policy:

* Until ``min_frames`` descriptors exist there are no clusters and every query is exhaustive.
* A full clustering (the configured clusterer, on a snapshot of the map) then gives centres, the
  cap D and one super keyframe per cluster. D is the clusterer's ``max_distance`` when it has
  one, else the largest member-to-centre distance of that clustering.
* Each new descriptor joins its nearest centre when it lies within D of it; otherwise it opens
  a new cluster whose centre and super keyframe it is. Centres do not move between full
  clusterings, so an assignment never changes a past routing decision.
* A full re-clustering is due every ``every`` new descriptors. ``mode="background"`` runs it in
  a worker thread on a snapshot of the first ``n`` descriptors and installs the result after
  the map's ``n + delay``-th descriptor, a frame fixed when the job starts (waiting there if
  the job has not finished); descriptors added meanwhile are assigned to the new centres then.
  The closures therefore never depend on thread timing, and a saved map records the pending
  job so that a loaded one installs it at the same frame. ``"sync"`` runs it inline when due;
  ``"manual"`` only when :meth:`recluster` is called.
* Queries route to the ``top_clusters`` clusters whose super keyframes are nearest, through
  the same :func:`~seqlpd.matching.coarse_to_fine.route_clusters` as the offline index.
"""

from __future__ import annotations

import itertools
import logging
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from seqlpd.core.clusterer import Clusterer
from seqlpd.matching.coarse_to_fine import route_clusters

logger = logging.getLogger(__name__)

ReclusterMode = Literal["background", "sync", "manual"]


@dataclass
class ClusterState:
    """The routing state: centres, super keyframes (indices and descriptors), cap, labels."""

    centres: np.ndarray  # (K, D) float32
    key_index: np.ndarray  # (K,) int64, database index of each super keyframe
    keys: np.ndarray  # (K, D) float32, their descriptors
    cap: float
    labels: np.ndarray  # (n_labelled,) int64
    n_clustered: int  # descriptors the last full clustering saw


class IncrementalClusters:
    """Nearest-centre assignment with the D check, plus periodic full re-clustering."""

    def __init__(self, clusterer: Clusterer[Any], *, top_clusters: int = 3, min_frames: int = 100,
                 every: int = 500, mode: ReclusterMode = "background", delay: int = 50
                 ) -> None:
        self.clusterer = clusterer
        self.top_clusters = top_clusters
        self.min_frames = min_frames
        self.every = every
        self.mode = mode
        self.delay = delay
        self.install_at: int | None = None  # map size at which the pending job takes effect
        self.pending_snapshot: int | None = None  # descriptors the pending job clusters
        self.state: ClusterState | None = None
        self.n_reclusterings = 0
        self._pool: ThreadPoolExecutor | None = None
        self._job: Future[ClusterState] | None = None
        # Labels in a buffer with spare capacity (``state.labels`` is a view of it) and each
        # cluster's members in order, so labelling a frame and listing the candidates of a
        # query cost O(1) amortised and O(members of the chosen clusters), not O(map).
        self._buf = np.zeros(0, np.int64)
        self._members: list[list[int]] = []

    # ---- full clustering -------------------------------------------------------------
    def cluster(self, snapshot: np.ndarray) -> ClusterState:
        """A full clustering of ``snapshot`` (the map's first rows), with its cap D."""
        res = self.clusterer.fit(snapshot)
        cap = self.clusterer.distance_cap(snapshot, res)
        return ClusterState(res.centres.copy(), res.super_keyframes.astype(np.int64),
                            snapshot[res.super_keyframes].copy(), cap,
                            res.labels.astype(np.int64), len(snapshot))

    def due(self, n: int) -> bool:
        """Whether a full clustering is due with ``n`` descriptors in the map."""
        if n < self.min_frames:
            return False
        return self.state is None or n - self.state.n_clustered >= self.every

    def step(self, db: np.ndarray) -> None:
        """Install a finished background job; start (or run) a clustering when due.

        ``db`` holds every descriptor added so far, in order; its newest row must already
        be labelled by :meth:`assign` when clusters exist.
        """
        if self.install_at is not None and len(db) >= self.install_at:
            self.install_pending(db)
        if self.mode == "manual" or not self.due(len(db)):
            return
        if self.mode == "sync":
            self.install(self.cluster(db.copy()), db)
        else:
            self.start(db)

    def start(self, db: np.ndarray, install_at: int | None = None) -> bool:
        """Start a full clustering of ``db`` in the worker thread, to take effect once the map
        holds ``install_at`` descriptors (default ``len(db) + delay``); False if one is
        already pending."""
        if self._job is not None or not len(db):
            return False
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="seqlpd-recluster")
        self._job = self._pool.submit(self.cluster, db.copy())
        self.pending_snapshot = len(db)
        self.install_at = len(db) + self.delay if install_at is None else install_at
        return True

    def recluster(self, db: np.ndarray) -> None:
        """Cluster the whole map now, in the calling thread (on demand)."""
        if len(db):
            self.install(self.cluster(db.copy()), db)

    def install_pending(self, db: np.ndarray) -> bool:
        """Install the pending background clustering now (waiting for it to finish);
        whether there was one."""
        if self._job is None:
            return False
        job, self._job = self._job, None
        self.install_at = self.pending_snapshot = None
        self.install(job.result(), db)
        return True

    def install(self, state: ClusterState, db: np.ndarray) -> None:
        """Route with ``state`` from now on; rows of ``db`` it did not see are assigned."""
        self._adopt(state)
        self.n_reclusterings += 1
        for i in range(state.n_clustered, len(db)):  # frames added while the job ran
            self.assign(db[i], i)
        logger.info("clusters: %d clusters over %d descriptors (cap D=%.4g)",
                    len(state.centres), state.n_clustered, state.cap)

    def restore(self, state: ClusterState | None, n_reclusterings: int, db: np.ndarray,
                pending: tuple[int, int] | None = None) -> None:
        """Take a saved routing state as it was; ``pending`` (descriptors clustered, install
        frame) restarts the job that was running when it was saved, on the same rows."""
        self.state = None
        if state is not None:
            self._adopt(state)
        self.n_reclusterings = n_reclusterings
        if pending is not None:
            n_snap, install_at = pending
            self.start(db[:n_snap], install_at=install_at)

    @property
    def pending(self) -> tuple[int, int] | None:
        """(descriptors clustered, map size at which it takes effect) of the pending job."""
        if self.pending_snapshot is None or self.install_at is None:
            return None
        return self.pending_snapshot, self.install_at

    def close(self) -> None:
        """Stop the worker thread (a running job is allowed to finish and stays pending, so a
        save after closing still records it)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def _adopt(self, state: ClusterState) -> None:
        """Take ``state`` and index its labels: the buffer and each cluster's members."""
        labels = np.asarray(state.labels, np.int64)
        self._buf = np.empty(max(2 * len(labels), 1024), np.int64)
        self._buf[:len(labels)] = labels
        state.labels = self._buf[:len(labels)]
        order = np.argsort(labels, kind="stable")
        bounds = np.searchsorted(labels[order], np.arange(len(state.centres) + 1))
        self._members = [order[a:b].tolist() for a, b in itertools.pairwise(bounds)]
        self.state = state

    # ---- incremental assignment and routing ------------------------------------------
    def assign(self, x: np.ndarray, index: int) -> int:
        """Label database entry ``index`` (descriptor ``x``); a new cluster beyond the cap."""
        s = self.state
        if s is None:
            return -1
        if index != len(s.labels):
            raise RuntimeError(f"cluster labels out of step: entry {index}, "
                               f"{len(s.labels)} labelled")
        d = np.sqrt(np.einsum("ij,ij->i", s.centres - x, s.centres - x))
        k = int(np.argmin(d))
        if d[k] > s.cap:
            k = len(s.centres)
            s.centres = np.vstack([s.centres, x[None]])
            s.keys = np.vstack([s.keys, x[None]])
            s.key_index = np.append(s.key_index, index)
            self._members.append([])
        if index == len(self._buf):
            grown = np.empty(2 * len(self._buf), np.int64)
            grown[:index] = self._buf[:index]
            self._buf = grown
        self._buf[index] = k
        s.labels = self._buf[:index + 1]
        self._members[k].append(index)
        return k

    def undo_assign(self, index: int) -> None:
        """Forget the label of entry ``index`` (and the cluster it opened, if it did)."""
        s = self.state
        if s is None or len(s.labels) <= index:
            return
        for i in range(len(s.labels) - 1, index - 1, -1):  # newest first, as they came
            self._members[int(s.labels[i])].pop()
        s.labels = self._buf[:index]
        opened = s.key_index >= index
        if opened.any():
            keep = ~opened
            s.centres, s.keys, s.key_index = s.centres[keep], s.keys[keep], s.key_index[keep]
            self._members = [m for m, k in zip(self._members, keep, strict=True) if k]

    def candidates(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        """Entries below ``limit`` in the clusters nearest ``query``; None = search all."""
        s = self.state
        if s is None:
            return None
        top = route_clusters(s.keys, query, self.top_clusters)
        found = [np.asarray(self._members[int(k)], np.int64) for k in top]
        # members are in insertion order, so those below ``limit`` are a prefix of each
        kept = [m[:np.searchsorted(m, limit)] for m in found]
        return np.sort(np.concatenate(kept)) if kept else np.zeros(0, np.int64)
