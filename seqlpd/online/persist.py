"""Turning a :class:`LoopDetector` into a store state and back (see :mod:`seqlpd.online.store`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from seqlpd.errors import ConfigError, DataError
from seqlpd.online.clusters import ClusterState
from seqlpd.online.params import DetectorStats, OnlineClosure
from seqlpd.online.state import component_block
from seqlpd.online.store import config_differences, load_state, save_state

if TYPE_CHECKING:
    from seqlpd.online.detector import LoopDetector


def components_spec(det: LoopDetector) -> dict[str, Any]:
    """The components a detector was built from, as config blocks."""
    clusterer = det.clusters.clusterer if det.clusters is not None else None
    return {"descriptor": component_block(det.descriptor),
            "matcher": component_block(det.matcher),
            "clusterer": component_block(clusterer),
            "verifier": det._verifier_block}


def save_detector(det: LoopDetector, path: str | Path) -> None:
    """Save everything needed to continue the stream exactly (caller holds the lock)."""
    m = det.map
    entries = [(i, m.frame_of(i), None if np.isnan(m.timestamps[i]) else float(m.timestamps[i]),
                m.descriptors[i], m.poses[i], m.points[i]) for i in range(len(m))]
    arrays: dict[str, np.ndarray] = {}
    cl = det.closures
    arrays["closure_ints"] = np.array([[c.query, c.match, c.accepted, c.reverse] for c in cl],
                                      dtype=np.int64).reshape(-1, 4)
    arrays["closure_floats"] = np.array(
        [[c.score, np.nan if c.fitness is None else c.fitness] for c in cl],
        dtype=np.float64).reshape(-1, 2)
    arrays["closure_poses"] = np.array(
        [np.full((4, 4), np.nan) if c.relative_pose is None else c.relative_pose for c in cl],
        dtype=np.float64).reshape(-1, 4, 4)
    cluster_meta: dict[str, Any] | None = None
    if det.clusters is not None and det.clusters.state is not None:
        s = det.clusters.state
        arrays.update(centres=s.centres, key_index=s.key_index, keys=s.keys, labels=s.labels)
        cluster_meta = {"cap": s.cap, "n_clustered": s.n_clustered,
                        "n_reclusterings": det.clusters.n_reclusterings}
    meta = {"map_id": det.map_id, "components": components_spec(det), "config": det.config,
            "online": det.params.model_dump(mode="json"), "stats": vars(det.stats),
            "last_timestamp": det._last_ts, "dim": det.descriptor.dim, "clusters": cluster_meta}
    save_state(path, {"entries": entries, "arrays": arrays, "meta": meta})


def load_detector(cls: type[LoopDetector], path: str | Path,
                  config: str | Path | dict[str, Any] | None = None) -> LoopDetector:
    """Rebuild a detector from a saved database."""
    from seqlpd.plugins.registry import build

    st = load_state(path)
    meta, arrays = st["meta"], st["arrays"]
    if config is not None:
        _check_same_config(path, meta, config)
    comp = meta["components"]
    try:
        parts = {k: None if v is None else build(k, v["type"], **v["params"])
                 for k, v in comp.items()}
    except (KeyError, TypeError) as exc:
        raise DataError(f"{path}: the saved component blocks are malformed: {exc}") from exc
    if parts.get("descriptor") is None or parts.get("matcher") is None:
        raise DataError(f"{path}: the saved database names no descriptor or no matcher")
    det = cls(parts["descriptor"], parts["matcher"],  # type: ignore[arg-type]
              clusterer=parts["clusterer"], verifier=parts["verifier"], config=meta["config"],
              **meta["online"])
    if meta["dim"] != det.descriptor.dim:
        raise DataError(f"{path}: saved descriptors have dimension {meta['dim']}, the rebuilt "
                        f"descriptor '{det.descriptor.name}' gives {det.descriptor.dim}")
    det.map_id = meta["map_id"]
    for _, frame, ts, desc, pose, pts in st["entries"]:
        det.map.append(desc, frame, ts, pose, pts)
    det.stats = DetectorStats(**meta["stats"])
    det._last_ts = meta["last_timestamp"]
    ci, cf, cp = arrays["closure_ints"], arrays["closure_floats"], arrays["closure_poses"]
    det.closures = [OnlineClosure(int(a[0]), int(a[1]), float(f[0]), bool(a[2]), bool(a[3]),
                                  None if np.isnan(p).any() else p,
                                  None if np.isnan(f[1]) else float(f[1]))
                    for a, f, p in zip(ci, cf, cp, strict=True)]
    if meta["clusters"] is not None and det.clusters is not None:
        cm = meta["clusters"]
        det.clusters.state = ClusterState(arrays["centres"], arrays["key_index"], arrays["keys"],
                                          float(cm["cap"]), arrays["labels"],
                                          int(cm["n_clustered"]))
        det.clusters.n_reclusterings = int(cm["n_reclusterings"])
        if len(arrays["labels"]) != len(det.map):
            raise DataError(f"{path}: {len(arrays['labels'])} cluster labels for "
                            f"{len(det.map)} entries: the file is inconsistent")
    return det


def _check_same_config(path: str | Path, meta: dict[str, Any],
                       config: str | Path | dict[str, Any]) -> None:
    from seqlpd.config.loader import load_config

    _, resolved = load_config(config)
    saved = meta.get("config")
    if saved is None:  # built from components: compare what the given config would build
        from seqlpd.plugins.registry import build

        saved_blocks = {k: v for k, v in meta["components"].items() if k != "verifier"}
        given = {k: None if resolved.get(k) is None else component_block(
            build(k, resolved[k]["type"], **resolved[k].get("params", {})))
            for k in saved_blocks}
        diffs = config_differences(saved_blocks, given)
    else:
        diffs = config_differences(saved, resolved)
    diffs = [d for d in diffs if not d.startswith(("runtime.", "name:", "dataset"))]
    if diffs:
        raise ConfigError(f"{path} was made by another pipeline config; differences (saved -> "
                          f"given): " + "; ".join(diffs), key="config")

