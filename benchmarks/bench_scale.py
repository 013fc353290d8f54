"""Query latency, memory and Recall@1 against map size: exhaustive NumPy, one cKDTree, and
SeqLPD's coarse-to-fine index (K-means++/elbow clusters routed by super keyframes).

Maps are clustered 256-d unit descriptors (``tests/synthetic.py:clustered_descriptors``, 200
places-of-a-kind). Queries are map entries plus small noise (a revisit); Recall@1 is the share
whose nearest returned entry is the revisited one. Latency is per single query (median, p95).

    python benchmarks/bench_scale.py                 # 10k, 100k, 1M
    python benchmarks/bench_scale.py --sizes 10000 100000 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from seqlpd.clustering.kmeans_elbow import KMeansElbow
from seqlpd.matching.coarse_to_fine import CoarseToFineIndex
from tests.synthetic import clustered_descriptors


def rss_mb() -> float:
    """Resident memory of this process in MiB (Linux)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def queries(db: np.ndarray, n: int, noise: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Noisy copies of ``n`` random map entries, and their indices (the truth)."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(db), n, replace=False)
    q = db[idx] + noise * rng.normal(size=(n, db.shape[1])).astype(np.float32)
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32), idx


def timed(fn: Any, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run ``fn`` on each query; return the answers and per-query milliseconds."""
    ans, ms = np.empty(len(qs), np.int64), np.empty(len(qs))
    for i, q in enumerate(qs):
        t0 = time.perf_counter()
        ans[i] = fn(q)
        ms[i] = (time.perf_counter() - t0) * 1000
    return ans, ms


def run_size(n: int, args: argparse.Namespace) -> list[dict[str, Any]]:
    """All methods at one map size."""
    db = clustered_descriptors(n, dim=256, n_centres=200, seed=0)
    qs, truth = queries(db, args.queries, args.noise, seed=1)
    rows = []

    def row(method: str, ans: np.ndarray, ms: np.ndarray, build_s: float, mem: float) -> None:
        rows.append({"n": n, "method": method, "median_ms": float(np.median(ms)),
                     "p95_ms": float(np.percentile(ms, 95)),
                     "recall1": float((ans == truth[:len(ans)]).mean()),
                     "build_s": build_s, "index_mb": mem, "n_queries": len(ms)})
        print(f"  {method:28s} median {rows[-1]['median_ms']:8.3f} ms  p95 "
              f"{rows[-1]['p95_ms']:8.3f} ms  R@1 {rows[-1]['recall1']:.3f}  build "
              f"{build_s:6.1f} s  index {mem:7.1f} MiB", flush=True)

    sq = np.einsum("ij,ij->i", db, db)
    ans, ms = timed(lambda q: int(np.argmin(sq - 2 * (db @ q))), qs)
    row("exhaustive numpy", ans, ms, 0.0, db.nbytes / 2**20)
    t0 = time.perf_counter()
    b = 64
    ans_b = np.concatenate([np.argmin(sq[None] - 2 * (qs[i:i + b] @ db.T), axis=1)
                            for i in range(0, len(qs), b)])
    per = (time.perf_counter() - t0) * 1000 / len(qs)
    row("exhaustive numpy, batch 64", ans_b, np.full(len(qs), per), 0.0, db.nbytes / 2**20)

    if n <= args.max_kdtree:
        from scipy.spatial import cKDTree

        m0, t0 = rss_mb(), time.perf_counter()
        tree = cKDTree(db)
        build_s, mem = time.perf_counter() - t0, rss_mb() - m0
        nk = min(len(qs), args.kdtree_queries)
        ans, ms = timed(lambda q: int(tree.query(q, k=1)[1]), qs[:nk])
        row("cKDTree", ans, ms, build_s, mem)
        del tree

    m0, t0 = rss_mb(), time.perf_counter()
    clusters = KMeansElbow(k_min=args.k_min, k_max=args.k_max, n_candidates=4).fit(db)
    build_s = time.perf_counter() - t0
    for top in args.top_clusters:
        index = CoarseToFineIndex(db, clusters, top_clusters=top)

        def c2f(q: np.ndarray, index: CoarseToFineIndex = index) -> int:
            cand = index.candidates(q)
            sub = db[cand]
            return int(cand[np.argmin(np.einsum("ij,ij->i", sub, sub) - 2 * (sub @ q))])

        ans, ms = timed(c2f, qs)
        mem = rss_mb() - m0 + 0.0
        row(f"coarse-to-fine K={clusters.n_clusters} top={top}", ans, ms, build_s,
            max(mem, clusters.labels.nbytes / 2**20))
    return rows


def main() -> None:
    """Parse arguments, run every size, print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--top-clusters", type=int, nargs="+", default=[4, 8])
    ap.add_argument("--k-min", type=int, default=64)
    ap.add_argument("--k-max", type=int, default=1024)
    ap.add_argument("--max-kdtree", type=int, default=1_000_000)
    ap.add_argument("--kdtree-queries", type=int, default=20)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    import torch

    print(f"machine: {os.cpu_count()} CPUs, torch threads {torch.get_num_threads()}, numpy "
          f"{np.__version__}; medians of single queries (the CPUs are shared: expect +-30%)")
    rows = []
    for n in args.sizes:
        print(f"n = {n}", flush=True)
        rows += run_size(n, args)
    print("\n| n | method | median ms | p95 ms | Recall@1 | vs exhaustive R@1 | build s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        base = next(b for b in rows if b["n"] == r["n"] and b["method"] == "exhaustive numpy")
        print(f"| {r['n']:,} | {r['method']} | {r['median_ms']:.3f} | {r['p95_ms']:.3f} | "
              f"{r['recall1']:.3f} | {100 * (r['recall1'] - base['recall1']):+.1f} pt | "
              f"{r['build_s']:.1f} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
