"""A content-addressed cache of stage outputs (descriptors, clusterings).

The key of an entry is the hash of exactly what the stage depends on: for descriptors the
dataset block (plus a stat fingerprint of the files it names) and the descriptor block (plus
the hash of its weights file); for clusterings the descriptors' key and the clusterer block.

Entries are written to a temporary file in the entry's folder, flushed and fsynced, then
renamed into place, so a reader sees either no entry or a complete one; a killed writer
leaves only a temporary file that no reader opens.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import zipfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.ablation.sweep import stable_hash
from seqlpd.types import ClusterResult

logger = logging.getLogger(__name__)

#: Bumped when the layout of an entry changes, so old entries are never misread.
CACHE_FORMAT = 1


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _stat_fingerprint(path: Path) -> dict[str, Any]:
    """Size and mtime of a file, or of a folder's direct entries (cheap on large corpora)."""
    if path.is_file():
        st = path.stat()
        return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}
    entries = sorted(path.iterdir())
    stats = [p.stat() for p in entries]
    return {"entries": len(entries), "size": sum(s.st_size for s in stats),
            "mtime_ns": max((s.st_mtime_ns for s in stats), default=0)}


def _path_params(params: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in sorted(params.items()):
        if isinstance(v, str) and ("/" in v or "." in v):
            p = Path(v).expanduser()
            if p.exists():
                out[k] = _stat_fingerprint(p)
    return out


def weights_identity(block: dict[str, Any]) -> dict[str, Any]:
    """What a descriptor's weights are: the sha256 of the checkpoint it loads, or the seed of
    the untrained network it builds (``trained`` says which); for a hand-crafted descriptor,
    the sha256 of any file its parameters name."""
    from seqlpd.assembly import build_block
    from seqlpd.config.schema import ComponentBlock

    descriptor = build_block("descriptor", ComponentBlock.model_validate(block))
    identity = descriptor.checkpoint_identity()
    if identity is not None:
        return identity
    params = block.get("params", {})
    files = {k: _file_sha256(Path(v).expanduser()) for k, v in sorted(params.items())
             if isinstance(v, str) and Path(v).expanduser().is_file()}
    return {"trained": None, "files": files}


def descriptor_key(dataset: dict[str, Any], descriptor: dict[str, Any]) -> str:
    """Cache key of the descriptors of ``dataset`` under ``descriptor``."""
    return stable_hash({"format": CACHE_FORMAT, "stage": "descriptors", "dataset": dataset,
                        "dataset_files": _path_params(dataset.get("params", {})),
                        "descriptor": descriptor, "weights": weights_identity(descriptor)})


def cluster_key(descriptors_key: str, clusterer: dict[str, Any]) -> str:
    """Cache key of a clustering of the descriptors stored under ``descriptors_key``."""
    return stable_hash({"format": CACHE_FORMAT, "stage": "clusters",
                        "descriptors": descriptors_key, "clusterer": clusterer})


class StageCache:
    """Entries under ``root/<stage>/<key[:2]>/<key>.npz``, each with a JSON ``meta`` record."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.stats: Counter[str] = Counter()

    def path(self, stage: str, key: str) -> Path:
        """Where the entry lives (whether or not it exists)."""
        return self.root / stage / key[:2] / f"{key}.npz"

    def has(self, stage: str, key: str) -> bool:
        """Whether a complete entry exists."""
        return self.path(stage, key).is_file()

    def get(self, stage: str, key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
        """Arrays and meta of an entry, or None when absent or unreadable (then removed)."""
        p = self.path(stage, key)
        if not p.is_file():
            self.stats[f"{stage}_miss"] += 1
            return None
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files if k != "__meta__"}
                meta = json.loads(str(z["__meta__"]))
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
            logger.warning("cache entry %s is unreadable (%s); it is removed and recomputed",
                           p, exc)
            p.unlink(missing_ok=True)
            self.stats[f"{stage}_miss"] += 1
            return None
        if meta.get("key") != key:
            logger.warning("cache entry %s holds key %s; ignored", p, meta.get("key"))
            self.stats[f"{stage}_miss"] += 1
            return None
        self.stats[f"{stage}_hit"] += 1
        return arrays, meta

    def put(self, stage: str, key: str, arrays: dict[str, np.ndarray],
            meta: dict[str, Any]) -> Path:
        """Write an entry atomically: temp file, fsync, rename, fsync of the folder."""
        p = self.path(stage, key)
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".tmp", dir=p.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, __meta__=np.array(json.dumps({**meta, "key": key})),
                         **arrays)  # type: ignore[arg-type]
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, p)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        dfd = os.open(p.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
        self.stats[f"{stage}_write"] += 1
        return p

    def put_clusters(self, key: str, clusters: ClusterResult, meta: dict[str, Any]) -> Path:
        """Store a ClusterResult (its ``info`` as JSON)."""
        info = json.dumps(clusters.info, default=_jsonable)
        return self.put("clusters", key, {"labels": clusters.labels, "centres": clusters.centres,
                                          "super_keyframes": clusters.super_keyframes},
                        {**meta, "info": info})

    def get_clusters(self, key: str) -> tuple[ClusterResult, dict[str, Any]] | None:
        """A stored ClusterResult and its meta, or None."""
        got = self.get("clusters", key)
        if got is None:
            return None
        a, meta = got
        return ClusterResult(a["labels"], a["centres"], a["super_keyframes"],
                             json.loads(meta.pop("info", "{}"))), meta


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


def atomic_write_text(path: Path, text: str) -> None:
    """Write a small text file atomically (temp + fsync + rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
