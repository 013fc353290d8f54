"""Query latency, memory and Recall@1 against map size: exhaustive NumPy, one cKDTree, and
SeqLPD's coarse-to-fine index (K-means clusters routed by super keyframes).

Maps are clustered 256-d unit descriptors (``tests/synthetic.py:clustered_descriptors``, 200
places-of-a-kind). Queries are map entries plus small noise (a revisit); Recall@1 is the share
whose nearest returned entry is the revisited one. Latency is per single query (median, p95),
plus the per-query cost when a batch of queries is answered at once. Clustering is timed
separately (``build s``): K from the clusterer's elbow on a 5,000-descriptor sample, centres
fitted with MiniBatchKMeans on at most ``--fit-sample`` descriptors, then every descriptor
labelled by its nearest centre.

    python benchmarks/bench_scale.py                 # 10k, 100k, 1M; writes the table + plot
    python benchmarks/bench_scale.py --sizes 10000 100000 --json out.json --no-plot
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from seqlpd.clustering.kmeans_elbow import KMeansElbow  # noqa: E402
from seqlpd.matching.coarse_to_fine import CoarseToFineIndex  # noqa: E402
from tests.synthetic import clustered_descriptors  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))

import _common  # noqa: E402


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
    """Answer each query alone (the timing loop is outside the query path)."""
    ans, ms = np.empty(len(qs), np.int64), np.empty(len(qs))
    for i, q in enumerate(qs):
        t0 = time.perf_counter()
        ans[i] = fn(q)
        ms[i] = (time.perf_counter() - t0) * 1000
    return ans, ms


def run_size(n: int, args: argparse.Namespace) -> list[dict[str, Any]]:
    """All methods at one map size."""
    t0 = time.perf_counter()
    db = clustered_descriptors(n, dim=256, n_centres=200, seed=0)
    qs, truth = queries(db, args.queries, args.noise, seed=1)
    print(f"  (map generated in {time.perf_counter() - t0:.1f} s)", flush=True)
    rows: list[dict[str, Any]] = []

    def row(method: str, ans: np.ndarray, ms: np.ndarray, batch_ms: float | None,
            build_s: float, mem: float, truth_: np.ndarray = truth) -> None:
        rows.append({"n": n, "method": method, "median_ms": float(np.median(ms)),
                     "p95_ms": float(np.percentile(ms, 95)), "batch_ms_per_query": batch_ms,
                     "recall1": float((ans == truth_[:len(ans)]).mean()),
                     "build_s": build_s, "index_mb": mem, "n_queries": len(ms)})
        r = rows[-1]
        bm = "-" if batch_ms is None else f"{batch_ms:.3f}"
        print(f"  {method:34s} median {r['median_ms']:8.3f} ms  p95 {r['p95_ms']:8.3f} ms  "
              f"batch {bm} ms/q  R@1 {r['recall1']:.3f}  build {build_s:6.1f} s  "
              f"index {mem:7.1f} MiB", flush=True)

    sq = np.einsum("ij,ij->i", db, db)
    ans, ms = timed(lambda q: int(np.argmin(sq - 2 * (db @ q))), qs)
    t0 = time.perf_counter()
    b = args.batch
    ans_b = np.concatenate([np.argmin(sq[None] - 2 * (qs[i:i + b] @ db.T), axis=1)
                            for i in range(0, len(qs), b)])
    per = (time.perf_counter() - t0) * 1000 / len(qs)
    assert (ans_b == ans).all(), "batched and single exhaustive answers differ"
    row("exhaustive numpy", ans, ms, per, 0.0, db.nbytes / 2**20)

    if n <= args.max_kdtree:
        from scipy.spatial import cKDTree

        m0, t0 = rss_mb(), time.perf_counter()
        tree = cKDTree(db)
        build_s, mem = time.perf_counter() - t0, rss_mb() - m0
        nk = min(len(qs), args.kdtree_queries if n >= 100_000 else len(qs))
        ans, ms = timed(lambda q: int(tree.query(q, k=1)[1]), qs[:nk])
        row("cKDTree", ans, ms, None, build_s, mem)
        del tree

    ks: list[int | None] = [None] + [k for k in args.fixed_k if k < n // 4]
    for k in ks:
        t0 = time.perf_counter()
        clusterer = KMeansElbow(k_min=args.k_min, k_max=args.k_max, n_candidates=4, k=k,
                                fit_sample=args.fit_sample if n > args.fit_sample else None)
        clusters = clusterer.fit(db)
        build_s = time.perf_counter() - t0
        label = "elbow " if k is None else ""
        print(f"  clustering: {clusters.info.get('reason')} ({build_s:.1f} s)", flush=True)
        for top in args.top_clusters:
            index = CoarseToFineIndex(db, clusters, top_clusters=top)
            t1 = time.perf_counter()
            packed = index._pack()
            pack_s = time.perf_counter() - t1
            mem = (sum(a.nbytes for a in packed) + index.keys.nbytes
                   + clusters.labels.nbytes) / 2**20
            index.nearest(qs[:1])  # first call builds nothing more, but warms caches
            ans, ms = timed(lambda q, ix=index: int(ix.nearest(q[None])[0][0]), qs)
            t1 = time.perf_counter()
            ans_bt = np.concatenate([index.nearest(qs[i:i + b])[0]
                                     for i in range(0, len(qs), b)])
            per = (time.perf_counter() - t1) * 1000 / len(qs)
            assert (ans_bt == ans).all(), "batched and single coarse-to-fine answers differ"
            row(f"coarse-to-fine {label}K={clusters.n_clusters} top={top}", ans, ms, per,
                build_s + pack_s, mem)
        del clusters
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown table; Recall@1 lost is against exhaustive search at the same size."""
    out = ["| n | method | median ms | p95 ms | batched ms/query | Recall@1 | lost vs "
           "exhaustive | index MiB | build s |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        base = next(b for b in rows if b["n"] == r["n"] and b["method"] == "exhaustive numpy")
        bm = "-" if r["batch_ms_per_query"] is None else f"{r['batch_ms_per_query']:.3f}"
        out.append(f"| {r['n']:,} | {r['method']} | {r['median_ms']:.3f} | {r['p95_ms']:.3f} "
                   f"| {bm} | {r['recall1']:.3f} | {100 * (base['recall1'] - r['recall1']):.1f}"
                   f" pt | {r['index_mb']:.0f} | {r['build_s']:.1f} |")
    return "\n".join(out)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Median single-query latency against map size, one line per method family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for m in sorted({r["method"] for r in rows}):
        pts = sorted((r["n"], r["median_ms"], r["p95_ms"]) for r in rows if r["method"] == m)
        if len(pts) < 2 and "fine" in m:
            continue
        x, y, p95 = zip(*pts, strict=True)
        line = ax.plot(x, y, "o-", label=m)[0]
        ax.plot(x, p95, ":", color=line.get_color(), lw=0.8)
    ax.axhline(5, color="k", lw=0.6, ls="--")
    ax.text(1.1e4, 5.5, "5 ms target", fontsize=8)
    ax.set(xscale="log", yscale="log", xlabel="descriptors in the map (256-d)",
           ylabel="single-query latency, ms (dotted: p95)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> None:
    """Parse arguments, run every size, print a markdown table, save JSON and the plot."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--top-clusters", type=int, nargs="+", default=[2, 4, 8])
    ap.add_argument("--k-min", type=int, default=32)
    ap.add_argument("--k-max", type=int, default=512)
    ap.add_argument("--fixed-k", type=int, nargs="*", default=[1024],
                    help="also run these K (skipping the elbow); dropped where K > n/4")
    ap.add_argument("--fit-sample", type=int, default=200_000)
    ap.add_argument("--max-kdtree", type=int, default=1_000_000)
    ap.add_argument("--kdtree-queries", type=int, default=20,
                    help="cKDTree queries at n >= 100k (it takes about as long as exhaustive)")
    ap.add_argument("--json", type=Path, default=None,
                    help="default: benchmarks/results/scale.json")
    ap.add_argument("--plot", type=Path, default=ROOT / "docs/img/scale_latency.png")
    ap.add_argument("--no-plot", action="store_true")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    args.json = _common.prepare_output(args.json or _common.RESULTS / "scale.json")
    if not args.no_plot:
        _common.prepare_output(args.plot)
    if args.setup_only:
        return
    import torch

    print(f"machine: {os.cpu_count()} CPUs, torch threads {torch.get_num_threads()}, numpy "
          f"{np.__version__}, load average {os.getloadavg()[0]:.2f}; medians of single queries")
    rows = []
    for n in args.sizes:
        print(f"n = {n:,}", flush=True)
        rows += run_size(n, args)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    print(f"\nload average at the end: {os.getloadavg()}")
    print(table(rows))
    if not args.no_plot:
        plot(rows, args.plot)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
