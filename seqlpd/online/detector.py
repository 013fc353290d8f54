"""``seqlpd.LoopDetector``: frame-by-frame loop-closure detection for a SLAM system.

Each :meth:`LoopDetector.add` describes the scan, appends it to the map, routes it through
the incrementally maintained clusters (:mod:`seqlpd.online.clusters`), runs the sequence
matcher on the allowed candidates, and verifies the best one geometrically.

Thread safety: every public method may be called from any thread. Methods that read or change
the map serialise on one internal lock, held for one frame's search and verification; the
descriptor of an ``add`` is computed before taking it, and a background re-clustering works on
a snapshot outside it, so neither blocks readers. Frames must come from one writer: two threads
calling ``add`` at once get an arbitrary (but consistent) frame order.
"""

from __future__ import annotations

import logging
import threading
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import Assembly, ConfigSource, VerifierSpec, assemble, from_components
from seqlpd.core.clusterer import Clusterer
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.matcher import Matcher
from seqlpd.errors import InputError, as_real_array
from seqlpd.export.common import check_pose
from seqlpd.matching.nearest import KeyIndex, coarse_key
from seqlpd.online.clusters import IncrementalClusters
from seqlpd.online.inputs import check_timestamp, clean_points
from seqlpd.online.params import DetectorStats, OnlineClosure
from seqlpd.online.snapshot import ClusterSnapshot, DetectorSnapshot, MapEntry
from seqlpd.online.state import MapState
from seqlpd.verification.candidates import stride_points, verify_candidates

logger = logging.getLogger(__name__)


class LoopDetector:
    """Online loop-closure detector; build it with :meth:`from_config` or from components."""

    def __init__(self, descriptor: DescriptorExtractor[Any], matcher: Matcher[Any], *,
                 clusterer: Clusterer[Any] | None = None, verifier: VerifierSpec = None,
                 config: dict[str, Any] | None = None, **online: Any) -> None:
        self._setup(from_components(descriptor, matcher, clusterer=clusterer,
                                    verifier=verifier, config=config, **online))

    @classmethod
    def from_assembly(cls, assembly: Assembly) -> LoopDetector:
        """A detector over the components and rules of ``assembly``."""
        det = cls.__new__(cls)
        det._setup(assembly)
        return det

    @classmethod
    def from_config(cls, source: ConfigSource, *, verifier: VerifierSpec = None,
                    **online: Any) -> LoopDetector:
        """Build from a pipeline config (YAML path, built-in name or mapping).

        ``verifier`` is a registered name, a ``{type, params}`` block or an instance, and
        replaces the config's; the other keywords are
        :class:`~seqlpd.config.schema.OnlineParams` and override the config's ``online``
        block. ``search.mode: exhaustive`` turns the clusters off; ``search.top_clusters`` is
        used unless ``top_clusters`` is given.
        """
        return cls.from_assembly(assemble(source, verifier=verifier, **online))

    def _setup(self, assembly: Assembly) -> None:
        self.assembly = assembly
        self.params = p = assembly.online
        self.descriptor = assembly.descriptor
        self.matcher = assembly.matcher
        self.verifier = assembly.verifier
        self.config = assembly.resolved
        self.recent = assembly.recent
        assert p.top_clusters is not None  # the assembly resolves it
        self.clusters = None if assembly.clusterer is None else IncrementalClusters(
            assembly.clusterer, top_clusters=p.top_clusters, min_frames=p.min_cluster_frames,
            every=p.recluster_every, mode=p.recluster, delay=p.recluster_delay)
        self.map = MapState(self.descriptor.dim)
        self.keys = KeyIndex(coarse_key(self.descriptor), assembly.search.top_k,
                             assembly.search.spread)
        self.closures: list[OnlineClosure] = []
        self.stats = DetectorStats()
        self.map_id = uuid.uuid4().hex
        self._last_ts: float | None = None
        self._fitted = -1
        self._lock = threading.RLock()
        self._closed = False

    # ---- the stream ------------------------------------------------------------------
    def add(self, points: np.ndarray, timestamp: float | None = None,
            pose: np.ndarray | None = None) -> list[OnlineClosure]:
        """Insert one scan and return the closures accepted for it (usually 0 or 1)."""
        self._check_open()
        xyz, n_bad = clean_points(points)
        ts, pose = self._check_meta(timestamp, pose)
        if len(xyz) < max(self.params.min_points, self.descriptor.min_points):
            with self._lock:
                frame = self._next_frame(ts, n_bad)
                self.stats.skipped_few_points += 1
            logger.warning("frame %d skipped: %d points, fewer than min_points=%d (%d skipped "
                           "so far)", frame, len(xyz), self.params.min_points,
                           self.stats.skipped_few_points)
            return []
        desc = self.descriptor.describe([xyz])[0]
        return self._insert(desc, ts, pose, xyz, n_bad)

    def add_descriptor(self, descriptor: np.ndarray, timestamp: float | None = None,
                       pose: np.ndarray | None = None,
                       points: np.ndarray | None = None) -> list[OnlineClosure]:
        """Insert a descriptor computed elsewhere (``points`` are needed to verify)."""
        self._check_open()
        desc = self._check_descriptor(descriptor)
        ts, pose = self._check_meta(timestamp, pose)
        xyz, n_bad = (None, 0) if points is None else clean_points(points)
        return self._insert(desc, ts, pose, xyz, n_bad)

    def query(self, points: np.ndarray | None = None, *, descriptor: np.ndarray | None = None,
              timestamp: float | None = None, pose: np.ndarray | None = None
              ) -> list[OnlineClosure]:
        """Look for closures of a scan (or descriptor) without adding it to the map.

        The query is treated as the next frame of the stream (the same exclusion applies) and
        its closures are returned but not recorded.
        """
        self._check_open()
        if (points is None) == (descriptor is None):
            raise InputError("query: pass exactly one of points= or descriptor=")
        if points is None and self.verifier is not None:
            raise InputError(f"verifier '{self.verifier.name}' needs the scan: pass points= "
                             f"to query, not descriptor=")
        kept = None
        if points is not None:
            xyz, _ = clean_points(points)
            desc = self.descriptor.describe([xyz])[0]
            kept = self._kept(xyz)
            kept = xyz if kept is None else kept
        else:
            desc = self._check_descriptor(descriptor)
        ts = None if timestamp is None else check_timestamp(timestamp)
        if pose is not None:
            pose = check_pose(pose, what="pose of the query")
        with self._lock:
            n = len(self.map)
            window = self.map.descriptors[max(0, n - self.matcher.window + 1):n]
            seq = np.vstack([window, desc[None]])
            travelled = self.map.travelled_to(pose) if pose is not None else None
            return self._search(seq, n, self.stats.frames, ts, travelled, kept, record=False)

    def recluster(self, wait: bool = True) -> None:
        """Re-cluster the whole map now. ``wait=True`` clusters in this thread (readers keep
        going meanwhile) and installs the result before returning; ``wait=False`` starts it
        in the background worker, to take effect ``recluster_delay`` frames later (or at
        :meth:`wait_for_clustering`)."""
        if self.clusters is None:
            return
        with self._lock:
            snapshot = self.map.descriptors.copy()
        if not wait:
            self.clusters.start(snapshot)
            return
        if len(snapshot):
            state = self.clusters.cluster(snapshot)
            with self._lock:
                self.clusters.install(state, self.map.descriptors)

    def wait_for_clustering(self) -> None:
        """Install the pending background re-clustering now, waiting for it to finish."""
        if self.clusters is not None:
            with self._lock:
                self.clusters.install_pending(self.map.descriptors)

    def close(self) -> None:
        """End the stream: stop the background worker. The map stays readable and savable."""
        if self.clusters is not None:
            self.clusters.close()
        self._closed = True

    def __enter__(self) -> LoopDetector:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return len(self.map)

    # ---- persistence -----------------------------------------------------------------
    def snapshot(self) -> DetectorSnapshot:
        """The detector's whole state as plain data (map rows are views: copy to keep)."""
        with self._lock:
            m = self.map
            entries = [MapEntry(m.frame_of(i),
                                None if np.isnan(m.timestamps[i]) else float(m.timestamps[i]),
                                m.descriptors[i], m.poses[i], m.points[i])
                       for i in range(len(m))]
            clusters = None if self.clusters is None else ClusterSnapshot(
                self.clusters.state, self.clusters.n_reclusterings, self.clusters.pending)
            return DetectorSnapshot(
                map_id=self.map_id, dim=self.descriptor.dim, blocks=self.assembly.blocks(),
                online=self.params.model_dump(mode="json"), config=self.config,
                entries=entries, closures=list(self.closures),
                stats=DetectorStats(**vars(self.stats)), last_timestamp=self._last_ts,
                clusters=clusters)

    @classmethod
    def restore(cls, snap: DetectorSnapshot, *, source: str | Path = "snapshot"
                ) -> LoopDetector:
        """Rebuild a detector from a snapshot; errors name ``source`` (e.g. the file)."""
        from seqlpd.assembly import from_blocks
        from seqlpd.errors import DataError

        det = cls.from_assembly(from_blocks(snap.blocks, snap.online, snap.config,
                                            source=source))
        if snap.dim != det.descriptor.dim:
            raise DataError(f"{source}: saved descriptors have dimension {snap.dim}, the "
                            f"rebuilt descriptor '{det.descriptor.name}' gives "
                            f"{det.descriptor.dim}")
        det.map_id = snap.map_id
        for e in snap.entries:
            det.map.append(e.descriptor, e.frame, e.timestamp, e.pose, e.points)
        det.stats = DetectorStats(**vars(snap.stats))
        det._last_ts = snap.last_timestamp
        det.closures = list(snap.closures)
        if snap.clusters is not None and det.clusters is not None:
            state = snap.clusters.state
            if state is not None and len(state.labels) != len(det.map):
                raise DataError(f"{source}: {len(state.labels)} cluster labels for "
                                f"{len(det.map)} entries: the file is inconsistent")
            det.clusters.restore(state, snap.clusters.n_reclusterings, det.map.descriptors,
                                 snap.clusters.pending)
        return det

    def save(self, path: str | Path) -> None:
        """Save the map (atomically; only frames not yet in the file are written)."""
        from seqlpd.online.persist import save_snapshot

        with self._lock:
            save_snapshot(self.snapshot(), path)

    @classmethod
    def load(cls, path: str | Path, *, config: ConfigSource | None = None) -> LoopDetector:
        """Load a saved detector. With ``config``, a differing pipeline is an error naming
        the keys that differ."""
        from seqlpd.online.persist import check_same_config, load_snapshot

        snap = load_snapshot(path)
        if config is not None:
            check_same_config(path, snap, config)
        return cls.restore(snap, source=path)

    # ---- internals -------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise InputError("the detector was closed; load it again to continue the stream")

    def _check_descriptor(self, descriptor: Any) -> np.ndarray:
        d = as_real_array(descriptor, "descriptor", np.float32)
        if d.ndim == 2 and d.shape[0] == 1:
            d = d[0]
        if d.shape != (self.descriptor.dim,):
            raise InputError(f"descriptor has shape {d.shape}; this detector's descriptor "
                             f"'{self.descriptor.name}' has dimension {self.descriptor.dim}")
        if not np.isfinite(d).all():
            raise InputError("descriptor holds NaN or inf")
        return d

    def _check_meta(self, timestamp: float | None, pose: np.ndarray | None
                    ) -> tuple[float | None, np.ndarray | None]:
        ts = None if timestamp is None else check_timestamp(timestamp)
        if ts is None and self.recent.needs_timestamps:
            raise InputError("exclude_seconds is set, so every frame needs a timestamp")
        if ts is not None and self._last_ts is not None and ts < self._last_ts:
            raise InputError(f"timestamp {ts} goes backwards (previous frame: {self._last_ts}); "
                             f"frames must arrive in time order")
        if pose is not None:
            pose = check_pose(pose, what=f"pose of frame {self.stats.frames}")
        elif self.recent.needs_travelled or self.matcher.needs_travelled:
            why = "exclude_metres is set" if self.recent.needs_travelled else \
                f"matcher '{self.matcher.name}' measures sequences in metres"
            raise InputError(f"{why}, so every frame needs a pose")
        return ts, pose

    def _next_frame(self, ts: float | None, n_bad: int) -> int:
        frame = self.stats.frames
        self.stats.frames += 1
        self.stats.dropped_nonfinite_points += n_bad
        if ts is not None:
            self._last_ts = ts
        return frame

    def _insert(self, desc: np.ndarray, ts: float | None, pose: np.ndarray | None,
                xyz: np.ndarray | None, n_bad: int) -> list[OnlineClosure]:
        if self.verifier is not None and xyz is None:
            raise InputError(f"verifier '{self.verifier.name}' needs the scan: pass points= to "
                             f"add_descriptor")
        with self._lock:
            if ts is not None and self._last_ts is not None and ts < self._last_ts:
                raise InputError(f"timestamp {ts} goes backwards (previous: {self._last_ts})")
            before = (DetectorStats(**vars(self.stats)), self._last_ts, len(self.closures))
            frame = self._next_frame(ts, n_bad)
            kept = self._kept(xyz)
            i = self.map.append(desc, frame, ts, pose, kept)
            try:
                self.stats.inserted += 1
                if self.clusters is not None:
                    self.clusters.assign(desc, i)
                seq = self.map.descriptors[max(0, i - self.matcher.window + 1):i + 1]
                out = self._search(seq, i, frame, ts, float(self.map.travelled[i]),
                                   xyz if kept is None else kept, record=True)
            except BaseException:
                # all or nothing: a frame that fails leaves the map as it was
                self.map.truncate(i)
                if self.clusters is not None:
                    self.clusters.undo_assign(i)
                self.stats, self._last_ts = before[0], before[1]
                del self.closures[before[2]:]
                self._fitted = -1
                raise
            if self.clusters is not None:
                self.clusters.step(self.map.descriptors)
            return out

    def _kept(self, xyz: np.ndarray | None) -> np.ndarray | None:
        """What the map stores of a scan. A query is verified with the same points, so both
        sides of a pair are prepared alike (and offline runs verify exactly as online)."""
        if xyz is None or self.params.keep_points == 0:
            return None
        return stride_points(xyz, self.params.keep_points, self.params.keep_voxel)

    def _search(self, seq: np.ndarray, i: int, frame: int, ts: float | None,
                travelled: float | None, verify_points: np.ndarray | None, *, record: bool
                ) -> list[OnlineClosure]:
        p = self.params
        n = len(self.map)
        limit = self.recent.limit(i, n, timestamps=self.map.timestamps, query_time=ts,
                                  travelled=self.map.travelled, query_travelled=travelled)
        cand = self._coarse(seq[-1], limit)
        if limit == 0 or (cand is not None and cand.size == 0):
            return []
        metres = self.matcher.needs_travelled
        if self._fitted != n:
            refit = self.matcher.fit if self._fitted < 0 else self.matcher.extend
            refit(self.map.descriptors, travelled=self.map.travelled if metres else None)
            self._fitted = n
        q_travelled = None
        if metres:
            q_travelled = self.map.travelled[i - len(seq) + 1:i + 1] if i < n else \
                np.append(self.map.travelled[n - len(seq) + 1:n],
                          np.nan if travelled is None else travelled)
        res = self.matcher.match(seq, query_index=i, candidates=cand, k=p.verify_top,
                                 limit=limit, query_travelled=q_travelled)
        if res.best is None:
            return []
        if p.threshold is not None and res.score < p.threshold:
            if record:
                self.stats.candidates_rejected_score += 1
            return []
        closure = self._verify(res.candidates, res.score, frame, seq[-1], verify_points,
                               record)
        if closure is None:
            return []
        if record:
            self.closures.append(closure)
            self.stats.closures += 1
        return [closure]

    def _coarse(self, query: np.ndarray, limit: int) -> np.ndarray | None:
        if self.clusters is not None:
            return self.clusters.candidates(query, limit)
        if self.assembly.search.nearest:
            return self.keys.candidates(self.map.descriptors, query, limit)
        return None

    def _verify(self, candidates: Any, score: float, frame: int, desc: np.ndarray,
                verify_points: np.ndarray | None, record: bool) -> OnlineClosure | None:
        if self.verifier is None:
            c = candidates[0]
            return OnlineClosure(frame, self.map.frame_of(c.index), score, True, c.reverse)
        assert verify_points is not None  # add and query refuse a verified frame without points
        found = verify_candidates(self.verifier, self.descriptor, verify_points, desc, candidates,
                                  lambda i: self.map.points[i], lambda i: self.map.descriptors[i])
        if found is None:
            if record:
                self.stats.candidates_rejected_verification += 1
            return None
        c, v = found
        return OnlineClosure(frame, self.map.frame_of(c.index), score, True, c.reverse,
                             v.relative_pose, v.fitness)
