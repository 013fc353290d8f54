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

from seqlpd.core.clusterer import Clusterer
from seqlpd.core.component import Component, validate_params
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.matcher import Matcher
from seqlpd.core.verifier import Verifier
from seqlpd.errors import InputError
from seqlpd.export.common import check_pose
from seqlpd.online.clusters import IncrementalClusters
from seqlpd.online.params import DetectorStats, OnlineClosure, OnlineParams
from seqlpd.online.state import MapState, component_block

logger = logging.getLogger(__name__)


class LoopDetector:
    """Online loop-closure detector; build it with :meth:`from_config` or from components."""

    def __init__(self, descriptor: DescriptorExtractor, matcher: Matcher, *,
                 clusterer: Clusterer | None = None, verifier: Verifier | None = None,
                 config: dict[str, Any] | None = None, **online: Any) -> None:
        self.params: OnlineParams = validate_params(  # type: ignore[assignment]
            _OnlineSettings, online, prefix="online")
        self.descriptor = descriptor
        self.matcher = matcher
        self.verifier = None if verifier is None or verifier.name == "none" else verifier
        self._verifier_block = component_block(verifier)
        self.config = config
        top = self.params.top_clusters or 3
        p = self.params
        self.clusters = None if clusterer is None else IncrementalClusters(
            clusterer, top_clusters=top, min_frames=p.min_cluster_frames,
            every=p.recluster_every, mode=p.recluster)
        self.map = MapState(descriptor.dim)
        self.closures: list[OnlineClosure] = []
        self.stats = DetectorStats()
        self.map_id = uuid.uuid4().hex
        self._last_ts: float | None = None
        self._fitted = -1
        self._lock = threading.RLock()
        self._closed = False

    @classmethod
    def from_config(cls, source: str | Path | dict[str, Any], *,
                    verifier: str | dict[str, Any] | Verifier | None = None,
                    **online: Any) -> LoopDetector:
        """Build from a pipeline config (YAML path, built-in name or mapping).

        ``verifier`` is a registered name, a ``{type, params}`` block or an instance; the
        other keywords are :class:`~seqlpd.online.params.OnlineParams`. ``search.mode:
        exhaustive`` turns the clusters off; ``search.top_clusters`` is used unless
        ``top_clusters`` is given.
        """
        from seqlpd.config.loader import load_config
        from seqlpd.pipeline.pipeline import build_block

        cfg, resolved = load_config(source)
        clusterer = build_block("clusterer", cfg.clusterer) if (
            cfg.clusterer is not None and cfg.search.mode == "coarse_to_fine") else None
        settings = {**cfg.online.model_dump(exclude_unset=True), **online}
        settings.setdefault("top_clusters", cfg.search.top_clusters)
        if verifier is None and cfg.verifier is not None:
            verifier = build_block("verifier", cfg.verifier)
        return cls(build_block("descriptor", cfg.descriptor), build_block("matcher", cfg.matcher),
                   clusterer=clusterer, verifier=_make_verifier(verifier), config=resolved,
                   **settings)

    # ---- the stream ------------------------------------------------------------------
    def add(self, points: np.ndarray, timestamp: float | None = None,
            pose: np.ndarray | None = None) -> list[OnlineClosure]:
        """Insert one scan and return the closures accepted for it (usually 0 or 1)."""
        self._check_open()
        xyz, n_bad = _clean_points(points)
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
        xyz, n_bad = (None, 0) if points is None else _clean_points(points)
        return self._insert(desc, ts, pose, xyz, n_bad)

    def query(self, points: np.ndarray | None = None, *, descriptor: np.ndarray | None = None,
              timestamp: float | None = None) -> list[OnlineClosure]:
        """Look for closures of a scan (or descriptor) without adding it to the map.

        The query is treated as the next frame of the stream (the same exclusion applies) and
        its closures are returned but not recorded.
        """
        self._check_open()
        if (points is None) == (descriptor is None):
            raise InputError("query: pass exactly one of points= or descriptor=")
        xyz = None
        if points is not None:
            xyz, _ = _clean_points(points)
            desc = self.descriptor.describe([xyz])[0]
        else:
            desc = self._check_descriptor(descriptor)
        ts = None if timestamp is None else _check_timestamp(timestamp)
        with self._lock:
            n = len(self.map)
            window = self.map.descriptors[max(0, n - self.matcher.window + 1):n]
            seq = np.vstack([window, desc[None]])
            return self._search(seq, n, self.stats.frames, ts, xyz, record=False)

    def recluster(self, wait: bool = True) -> None:
        """Re-cluster the whole map now (in this thread; the query path keeps going after)."""
        if self.clusters is None:
            return
        with self._lock:
            snapshot = self.map.descriptors
        if wait:
            state, n_snap = self.clusters._cluster(snapshot.copy())
            with self._lock:
                self.clusters._install(state, n_snap, self.map.descriptors)

    def wait_for_clustering(self) -> None:
        """Block until a background re-clustering has finished, then install it."""
        if self.clusters is not None:
            self.clusters.wait()
            with self._lock:
                self.clusters._install_finished(self.map.descriptors)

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
    def save(self, path: str | Path) -> None:
        """Save the map (atomically; only frames not yet in the file are written)."""
        from seqlpd.online.persist import save_detector

        with self._lock:
            save_detector(self, path)

    @classmethod
    def load(cls, path: str | Path, *, config: str | Path | dict[str, Any] | None = None
             ) -> LoopDetector:
        """Load a saved detector. With ``config``, a differing pipeline is an error naming
        the keys that differ."""
        from seqlpd.online.persist import load_detector

        return load_detector(cls, path, config=config)

    # ---- internals -------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise InputError("the detector was closed; load it again to continue the stream")

    def _check_descriptor(self, descriptor: Any) -> np.ndarray:
        d = np.asarray(descriptor, dtype=np.float32)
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
        ts = None if timestamp is None else _check_timestamp(timestamp)
        if ts is None and self.params.exclude_seconds is not None:
            raise InputError("exclude_seconds is set, so every frame needs a timestamp")
        if ts is not None and self._last_ts is not None and ts < self._last_ts:
            raise InputError(f"timestamp {ts} goes backwards (previous frame: {self._last_ts}); "
                             f"frames must arrive in time order")
        if pose is not None:
            pose = check_pose(pose, what=f"pose of frame {self.stats.frames}")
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
            frame = self._next_frame(ts, n_bad)
            kept = None if xyz is None or self.params.keep_points == 0 else \
                _stride(xyz, self.params.keep_points)
            i = self.map.append(desc, frame, ts, pose, kept)
            self.stats.inserted += 1
            if self.clusters is not None:
                self.clusters.assign(desc, i)
            seq = self.map.descriptors[max(0, i - self.matcher.window + 1):i + 1]
            out = self._search(seq, i, frame, ts, xyz, record=True)
            if self.clusters is not None:
                self.clusters.step(self.map.descriptors)
            return out

    def _search(self, seq: np.ndarray, i: int, frame: int, ts: float | None,
                xyz: np.ndarray | None, *, record: bool) -> list[OnlineClosure]:
        p = self.params
        limit = i + 1 if p.exclude_recent is None else max(0, i - p.exclude_recent + 1)
        if p.exclude_seconds is not None and ts is not None:
            limit = min(limit, self.map.before(ts - p.exclude_seconds, i))
        limit = min(limit, len(self.map))
        cand = None if self.clusters is None else self.clusters.candidates(seq[-1], limit)
        if cand is None and limit < len(self.map):
            cand = np.arange(limit, dtype=np.int64)
        elif cand is not None:
            cand = cand[cand < limit]
        if limit == 0 or (cand is not None and cand.size == 0):
            return []
        if self._fitted != len(self.map):
            self.matcher.fit(self.map.descriptors)
            self._fitted = len(self.map)
        res = self.matcher.match(seq, query_index=i, candidates=cand, k=p.verify_top)
        if res.best is None:
            return []
        if p.threshold is not None and res.score < p.threshold:
            if record:
                self.stats.candidates_rejected_score += 1
            return []
        closure = self._verify(res.candidates, res.score, frame, seq[-1], xyz, record)
        if closure is None:
            return []
        if record:
            self.closures.append(closure)
            self.stats.closures += 1
        return [closure]

    def _verify(self, candidates: Any, score: float, frame: int, desc: np.ndarray,
                xyz: np.ndarray | None, record: bool) -> OnlineClosure | None:
        if self.verifier is None:
            c = candidates[0]
            return OnlineClosure(frame, self.map.frame_of(c.index), score, True, c.reverse)
        assert xyz is not None
        yaw_fn = getattr(self.descriptor, "relative_yaw", None)
        for c in candidates:
            match_pts = self.map.points[c.index]
            if match_pts is None:
                raise InputError(f"frame {self.map.frame_of(c.index)} has no stored points "
                                 f"to verify against (keep_points=0 or added without points)")
            yaw = yaw_fn(desc, self.map.descriptors[c.index]) if callable(yaw_fn) else None
            v = self.verifier.verify(xyz, match_pts, initial_yaw=yaw)
            if v.accepted:
                return OnlineClosure(frame, self.map.frame_of(c.index), score, True, c.reverse,
                                     v.relative_pose, v.fitness)
        if record:
            self.stats.candidates_rejected_verification += 1
        return None


class _OnlineSettings(Component):
    """Lets :func:`validate_params` name the online settings in its errors (not registered)."""

    kind = "online"
    name = "detector"
    Params = OnlineParams


def _make_verifier(v: str | dict[str, Any] | Verifier | None) -> Verifier | None:
    from seqlpd.plugins.registry import build

    if v is None or isinstance(v, Verifier):
        return v
    if isinstance(v, str):
        return build("verifier", v)
    return build("verifier", v["type"], **v.get("params", {}))


def _check_timestamp(t: Any) -> float:
    ts = float(t)
    if not np.isfinite(ts):
        raise InputError(f"timestamp must be finite, got {t!r}")
    return ts


def _clean_points(points: Any) -> tuple[np.ndarray, int]:
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"points have shape {arr.shape}; expected (N, 3) or (N, 4)")
    ok = np.isfinite(arr[:, :3]).all(axis=1)
    n_bad = int((~ok).sum())
    if n_bad:
        logger.warning("dropped %d points with NaN or inf coordinates", n_bad)
        arr = arr[ok]
    return np.ascontiguousarray(arr, dtype=np.float32), n_bad


def _stride(xyz: np.ndarray, keep: int) -> np.ndarray:
    pts = xyz[:, :3]
    if len(pts) <= keep:
        return pts.copy()
    return pts[np.linspace(0, len(pts) - 1, keep).astype(np.int64)].copy()
