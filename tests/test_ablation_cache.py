"""The stage cache: content-addressed keys, atomic entries, partial entries never read."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from seqlpd.ablation.cache import StageCache, cluster_key, descriptor_key, weights_identity
from seqlpd.types import ClusterResult

DS = {"type": "folder", "params": {"path": "/x"}}


def test_keys_follow_exactly_the_stage_inputs() -> None:
    m2dp = {"type": "m2dp", "params": {}}
    k = descriptor_key(DS, m2dp)
    assert k == descriptor_key(dict(DS), {"type": "m2dp", "params": {}})
    assert k != descriptor_key(DS, {"type": "m2dp", "params": {"t": 8}})
    assert k != descriptor_key({"type": "folder", "params": {"path": "/y"}}, m2dp)
    c = cluster_key(k, {"type": "kmeans_elbow", "params": {"k_max": 8}})
    assert c != cluster_key(k, {"type": "kmeans_elbow", "params": {"k_max": 9}})
    assert c != cluster_key(descriptor_key(DS, {"type": "m2dp", "params": {"t": 8}}),
                            {"type": "kmeans_elbow", "params": {"k_max": 8}})


def test_weights_file_content_is_in_the_key(tmp_path: Path) -> None:
    w = tmp_path / "w.pt"
    w.write_bytes(b"first")
    block = {"type": "pointnetvlad", "params": {"weights": str(w)}}
    ident = weights_identity(block)
    assert ident["trained"] is True
    k1 = descriptor_key(DS, block)
    w.write_bytes(b"second")  # same path, other checkpoint: must not hit the old entry
    assert descriptor_key(DS, block) != k1
    untrained = weights_identity({"type": "pointnetvlad", "params": {"weights": None}})
    assert untrained == {"trained": False, "seed": 0}


def test_roundtrip_and_counters(tmp_path: Path) -> None:
    cache = StageCache(tmp_path)
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    assert cache.get("descriptors", "ab" * 32) is None
    cache.put("descriptors", "ab" * 32, {"descriptors": a}, {"n": 3})
    arrays, meta = cache.get("descriptors", "ab" * 32)  # type: ignore[misc]
    np.testing.assert_array_equal(arrays["descriptors"], a)
    assert meta["n"] == 3
    assert cache.stats == {"descriptors_miss": 1, "descriptors_write": 1, "descriptors_hit": 1}
    cl = ClusterResult(np.array([0, 1, 1]), np.zeros((2, 4)), np.array([0, 2]), {"k": 2})
    cache.put_clusters("cd" * 32, cl, {"seconds": 0.1})
    back, _ = cache.get_clusters("cd" * 32)  # type: ignore[misc]
    np.testing.assert_array_equal(back.labels, cl.labels)
    assert back.info == {"k": 2} and back.n_clusters == 2


def test_partial_and_corrupt_entries_are_never_read(tmp_path: Path) -> None:
    cache = StageCache(tmp_path)
    key = "ef" * 32
    p = cache.path("descriptors", key)
    p.parent.mkdir(parents=True)
    # what a writer killed mid-write leaves: a temporary file, never the entry's name
    (p.parent / f".{key}.123.tmp").write_bytes(b"PK\x03\x04 half")
    assert not cache.has("descriptors", key) and cache.get("descriptors", key) is None
    p.write_bytes(b"PK\x03\x04 truncated zip")  # even a damaged final file is not trusted
    assert cache.get("descriptors", key) is None and not p.exists()


def test_interrupted_put_leaves_no_entry(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                         ) -> None:
    cache = StageCache(tmp_path)

    def boom(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(KeyboardInterrupt):
        cache.put("descriptors", "12" * 32, {"descriptors": np.ones((2, 2))}, {})
    assert not cache.has("descriptors", "12" * 32)
    assert list(cache.path("descriptors", "12" * 32).parent.iterdir()) == []
