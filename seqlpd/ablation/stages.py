"""The three jobs of a sweep, as picklable module-level functions that engines run anywhere:
extract descriptors, cluster them, run one pipeline on cached stages.

Each job takes plain data (config mappings, paths, keys) and reads or writes the shared
cache itself, so a worker on another machine needs only the shared folder.
"""

from __future__ import annotations

import logging
import os
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.ablation.cache import StageCache, atomic_write_text, weights_identity

logger = logging.getLogger(__name__)


def open_dataset_block(block: dict[str, Any]) -> Any:
    """Build the dataset a config block names."""
    from seqlpd.assembly import build_block

    return build_block("dataset", block)


def describe_job(cache_root: str, key: str, dataset: dict[str, Any],
                 descriptor: dict[str, Any], batch_size: int) -> dict[str, Any]:
    """Extract and cache the descriptors of a dataset (skipped if another worker did)."""
    from seqlpd.assembly import build_block

    cache = StageCache(Path(cache_root))
    if cache.has("descriptors", key):
        return {"key": key, "computed": False}
    t0 = time.perf_counter()
    ds = open_dataset_block(dataset)
    t_open = time.perf_counter() - t0
    extractor = build_block("descriptor", descriptor)
    n = len(ds)
    desc = np.empty((n, extractor.dim), np.float32)
    t1 = time.perf_counter()
    for start in range(0, n, batch_size):
        idx = range(start, min(n, start + batch_size))
        desc[start:idx.stop] = extractor.describe([ds[i].points for i in idx])
    seconds = time.perf_counter() - t1
    return store_descriptors(cache, key, ds, desc, descriptor, seconds, t_open)


def store_descriptors(cache: StageCache, key: str, ds: Any, desc: np.ndarray,
                      descriptor: dict[str, Any], seconds: float, open_seconds: float
                      ) -> dict[str, Any]:
    """Put descriptors (and the dataset's ground-plane positions, for plots) in the cache."""
    arrays = {"descriptors": desc}
    poses = ds.poses
    if poses is not None:
        arrays["xy"] = np.asarray(poses)[:, :2, 3].astype(np.float64)
    meta = {"n": len(desc), "dim": int(desc.shape[1]), "seconds": seconds,
            "open_seconds": open_seconds, "ms_per_frame": 1000.0 * seconds / max(len(desc), 1),
            "weights": weights_identity(descriptor), "host": os.uname().nodename,
            "pid": os.getpid()}
    cache.put("descriptors", key, arrays, meta)
    logger.info("descriptor extraction: %s, %d frames in %.1f s (key %s)", descriptor["type"],
                len(desc), seconds, key[:12])
    return {"key": key, "computed": True, **meta}


def cluster_job(cache_root: str, key: str, desc_key: str, clusterer: dict[str, Any]
                ) -> dict[str, Any]:
    """Cluster cached descriptors and cache the result."""
    from seqlpd.assembly import build_block

    cache = StageCache(Path(cache_root))
    if cache.has("clusters", key):
        return {"key": key, "computed": False}
    got = cache.get("descriptors", desc_key)
    if got is None:
        raise RuntimeError(f"descriptors {desc_key[:12]} are not in the cache {cache_root}")
    desc = got[0]["descriptors"]
    t0 = time.perf_counter()
    clusters = build_block("clusterer", clusterer).fit(desc)
    seconds = time.perf_counter() - t0
    cache.put_clusters(key, clusters, {"seconds": seconds, "k": clusters.n_clusters,
                                       "descriptors": desc_key})
    return {"key": key, "computed": True, "seconds": seconds, "k": clusters.n_clusters}


def run_job(cache_root: str, runs_dir: str, name: str, config: dict[str, Any],
            desc_key: str, clus_key: str | None, config_hash: str) -> dict[str, Any]:
    """Run one pipeline on cached descriptors (and clusters); write and return its record.

    Any exception becomes a ``failed`` record, so one bad run never stops a sweep.
    """
    import json

    record: dict[str, Any] = {"name": name, "config_hash": config_hash, "status": "failed"}
    t0 = time.perf_counter()
    try:
        record.update(_run(StageCache(Path(cache_root)), Path(runs_dir), name, config,
                           desc_key, clus_key))
        record["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - recorded in the report; the sweep goes on
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc(limit=8)
        logger.error("run %s failed: %s", name, record["error"])
    record["seconds"] = time.perf_counter() - t0
    atomic_write_text(Path(runs_dir) / name / "record.json",
                      json.dumps(record, indent=2, sort_keys=True, default=float) + "\n")
    return record


def _run(cache: StageCache, runs_dir: Path, name: str, config: dict[str, Any], desc_key: str,
         clus_key: str | None) -> dict[str, Any]:
    from seqlpd.assembly import assemble
    from seqlpd.config.loader import resolve_config
    from seqlpd.pipeline import Pipeline

    got = cache.get("descriptors", desc_key)
    if got is None:
        raise RuntimeError(f"descriptors {desc_key[:12]} are missing from the cache (their "
                           f"extraction failed)")
    arrays, dmeta = got
    clusters = None
    if clus_key is not None:
        cgot = cache.get_clusters(clus_key)
        if cgot is None:
            raise RuntimeError(f"clusters {clus_key[:12]} are missing from the cache (their "
                               f"clustering failed)")
        clusters, cmeta = cgot
    cfg = resolve_config(config)
    cfg.runtime.progress = False
    pipe = Pipeline(assemble(cfg, resolved=config))
    dataset = open_dataset_block(config["dataset"])
    res = pipe.run(dataset, out=runs_dir / name, descriptors=arrays["descriptors"],
                   clusters=clusters)
    metrics = dict(res.metrics)
    metrics.update(candidate_recall(dataset, config, res.results))
    timing = metrics.pop("timing_ms", {})
    times = {"describe_ms_per_frame": dmeta["ms_per_frame"],
             "cluster_s": cmeta["seconds"] if clusters is not None else 0.0,
             "match_ms_per_query": sum(timing.get(s, {}).get("median", 0.0)
                                       for s in ("coarse", "fine")),
             "match_s": sum(timing.get(s, {}).get("total", 0.0) for s in ("coarse", "fine"))
             / 1000.0}
    return {"metrics": metrics, "times": times, "timing_ms": timing,
            "folder": str(res.folder) if res.folder else None,
            "weights": dmeta.get("weights", {}), "n_frames": int(dmeta["n"])}


def candidate_recall(dataset: Any, config: dict[str, Any], results: list[Any]
                     ) -> dict[str, float]:
    """Recall@1 and Recall@1% over the queries that have a true loop: whether a true partner
    is among the matcher's top 1 (top 1% of the database) candidates. Needs poses."""
    if dataset.poses is None:
        return {}
    from seqlpd.data.groundtruth import loop_ground_truth

    ev = config.get("evaluation", {})
    gt = loop_ground_truth(dataset.poses, radius=ev.get("radius", 4.0),
                           min_gap_frames=ev.get("min_gap_frames", 50),
                           min_gap_seconds=ev.get("min_gap_seconds"),
                           timestamps=dataset.timestamps)
    pos = [r for r in results if gt.query_has_loop[r.query]]
    if not pos:
        return {"recall_at_1": float("nan"), "recall_at_1pct": float("nan")}
    top1 = top_pct = 0
    for r in pos:
        n_pct = max(round((r.query + 1) / 100.0), 1)
        idx = np.array([c.index for c in r.candidates[:n_pct]], np.int64)
        if idx.size:
            ok = gt.is_match(np.full(idx.size, r.query), idx)
            top1 += bool(ok[0])
            top_pct += bool(ok.any())
    return {"recall_at_1": top1 / len(pos), "recall_at_1pct": top_pct / len(pos)}
