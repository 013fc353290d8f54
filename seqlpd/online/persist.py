"""A :class:`~seqlpd.online.snapshot.DetectorSnapshot` to a store state and back (see
:mod:`seqlpd.online.store`). Only the snapshot type crosses this boundary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import ConfigSource
from seqlpd.errors import ConfigError, DataError
from seqlpd.online.clusters import ClusterState
from seqlpd.online.params import DetectorStats, OnlineClosure
from seqlpd.online.snapshot import ClusterSnapshot, DetectorSnapshot, MapEntry
from seqlpd.online.store import config_differences, load_state, save_state


def save_snapshot(snap: DetectorSnapshot, path: str | Path) -> None:
    """Save a snapshot (atomically; rows the file already holds are not rewritten)."""
    entries = [(i, e.frame, e.timestamp, e.descriptor, e.pose, e.points)
               for i, e in enumerate(snap.entries)]
    cl = snap.closures
    arrays: dict[str, np.ndarray] = {
        "closure_ints": np.array([[c.query, c.match, c.accepted, c.reverse] for c in cl],
                                 dtype=np.int64).reshape(-1, 4),
        "closure_floats": np.array(
            [[c.score, np.nan if c.fitness is None else c.fitness] for c in cl],
            dtype=np.float64).reshape(-1, 2),
        "closure_poses": np.array(
            [np.full((4, 4), np.nan) if c.relative_pose is None else c.relative_pose
             for c in cl], dtype=np.float64).reshape(-1, 4, 4),
    }
    cluster_meta: dict[str, Any] | None = None
    if snap.clusters is not None and (snap.clusters.state is not None or snap.clusters.pending):
        cluster_meta = {"n_reclusterings": snap.clusters.n_reclusterings, "state": None,
                        "pending": snap.clusters.pending}
        s = snap.clusters.state
        if s is not None:
            arrays.update(centres=s.centres, key_index=s.key_index, keys=s.keys,
                          labels=s.labels)
            cluster_meta["state"] = {"cap": s.cap, "n_clustered": s.n_clustered}
    meta = {"map_id": snap.map_id, "components": snap.blocks, "config": snap.config,
            "online": snap.online, "stats": vars(snap.stats),
            "last_timestamp": snap.last_timestamp, "dim": snap.dim, "clusters": cluster_meta}
    save_state(path, {"entries": entries, "arrays": arrays, "meta": meta})


def load_snapshot(path: str | Path) -> DetectorSnapshot:
    """Read and verify a saved detector database as a snapshot."""
    st = load_state(path)
    meta, arrays = st["meta"], st["arrays"]
    try:
        entries = [MapEntry(frame, ts, desc, pose, pts)
                   for _, frame, ts, desc, pose, pts in st["entries"]]
        ci, cf, cp = arrays["closure_ints"], arrays["closure_floats"], arrays["closure_poses"]
        closures = [OnlineClosure(int(a[0]), int(a[1]), float(f[0]), bool(a[2]), bool(a[3]),
                                  None if np.isnan(p).any() else p,
                                  None if np.isnan(f[1]) else float(f[1]))
                    for a, f, p in zip(ci, cf, cp, strict=True)]
        clusters = None
        if meta["clusters"] is not None:
            cm = meta["clusters"]
            sm, state = cm["state"], None
            if sm is not None:
                state = ClusterState(arrays["centres"], arrays["key_index"], arrays["keys"],
                                     float(sm["cap"]), arrays["labels"], int(sm["n_clustered"]))
            pending = None if cm["pending"] is None else (int(cm["pending"][0]),
                                                          int(cm["pending"][1]))
            clusters = ClusterSnapshot(state, int(cm["n_reclusterings"]), pending)
        return DetectorSnapshot(
            map_id=meta["map_id"], dim=int(meta["dim"]), blocks=meta["components"],
            online=meta["online"], config=meta["config"], entries=entries,
            closures=closures, stats=DetectorStats(**meta["stats"]),
            last_timestamp=meta["last_timestamp"], clusters=clusters)
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{path}: the detector database is incomplete or malformed "
                        f"({type(exc).__name__}: {exc})") from exc


def check_same_config(path: str | Path, snap: DetectorSnapshot, config: ConfigSource) -> None:
    """Raise a ConfigError naming the keys where ``config`` differs from the saved map's."""
    from seqlpd.assembly import build_block, component_block
    from seqlpd.config.loader import load_config

    _, resolved = load_config(config)
    if snap.config is None:  # built from components: compare what the config would build
        saved = {k: v for k, v in snap.blocks.items() if k != "verifier"}
        given = {k: None if resolved.get(k) is None else
                 component_block(build_block(k, resolved[k])) for k in saved}
        diffs = config_differences(saved, given)
    else:
        diffs = config_differences(snap.config, resolved)
    diffs = [d for d in diffs if not d.startswith(("runtime.", "name:", "dataset"))]
    if diffs:
        raise ConfigError(f"{path} was made by another pipeline config; differences (saved -> "
                          f"given): " + "; ".join(diffs), key="config")

