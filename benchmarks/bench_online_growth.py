"""How the online step's cost grows with the map: ``add_descriptor`` medians, p99 and the
process's resident memory per sixth of a long synthetic drive (place descriptors along a
looping route, 1 m per frame, poses given), for a pipeline config. M2DP-like configs get
192-d descriptors; the config's own descriptor sets the length otherwise (Scan Context:
1200, non-negative like its max heights).

    python benchmarks/bench_online_growth.py --config m2dp_metres.yaml --frames 9000
    python benchmarks/bench_online_growth.py --config m2dp.yaml --frames 9000
    python benchmarks/bench_online_growth.py --config demo.yaml --frames 100000 \
        --segment 10000 --threads 1
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    """Feed the drive frame by frame; print and write the per-segment medians."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--config", default="m2dp_metres.yaml")
    ap.add_argument("--frames", type=int, default=9000)
    ap.add_argument("--recluster", default="sync", help="online.recluster for the run")
    ap.add_argument("--threads", type=int, default=None,
                    help="BLAS threads (default: the library's); 1 makes the CPU time below "
                         "the whole of each add's work")
    ap.add_argument("--segment", type=int, default=None,
                    help="adds per reported segment (default: a sixth of the drive)")
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    out = _common.prepare_output(args.json or _common.RESULTS / "online_growth.json")
    if args.setup_only:
        return
    from seqlpd import LoopDetector
    from seqlpd.config.loader import load_config
    from tests.synthetic import place_descriptors, route_with_loops

    logging.disable(logging.WARNING)
    xy = route_with_loops(n_lap=-(-args.frames // 3), spacing=1.0)[:args.frames]
    _, cfg = load_config(args.config)
    if cfg["descriptor"]["type"] == "m2dp":
        cfg["descriptor"] = {"type": "m2dp", "params": {"p": 4, "q": 16, "t": 16, "l": 8}}
    det = LoopDetector.from_config(cfg, recluster=args.recluster)
    dim = det.descriptor.dim
    desc = place_descriptors(xy, dim=dim, noise=0.1, scale=6.0).astype(np.float32)
    if cfg["descriptor"]["type"] != "m2dp":
        desc = np.abs(desc)
    from threadpoolctl import threadpool_limits

    limits = threadpool_limits(args.threads) if args.threads else None
    ms = np.empty(len(desc))
    cpu = np.empty(len(desc))  # this thread's CPU time: what other processes cannot inflate
    rss = np.empty(len(desc))
    pose = np.eye(4)
    for i, d in enumerate(desc):
        pose = pose.copy()
        pose[:2, 3] = xy[i]
        t0, c0 = time.perf_counter(), time.thread_time()
        det.add_descriptor(d, timestamp=0.1 * i, pose=pose)
        ms[i] = (time.perf_counter() - t0) * 1e3
        cpu[i] = (time.thread_time() - c0) * 1e3
        rss[i] = _rss_mb()
    det.close()
    if limits is not None:
        limits.unregister()
    seg = args.segment or len(ms) // 6
    starts = list(range(0, len(ms) - seg + 1, seg))
    if starts[-1] + seg < len(ms):  # the last segment ends with the last add
        starts.append(len(ms) - seg)
    rows = [{"adds": [a, a + seg], "median_ms": float(np.median(ms[a:a + seg])),
             "p99_ms": float(np.percentile(ms[a:a + seg], 99)),
             "max_ms": float(ms[a:a + seg].max()), "rss_mb_end": float(rss[a + seg - 1]),
             "cpu_median_ms": float(np.median(cpu[a:a + seg])),
             "cpu_p99_ms": float(np.percentile(cpu[a:a + seg], 99))}
            for a in starts]
    # what the map holds per frame: the descriptor, frame id, timestamp, metres, 4x4 pose
    stored_kb = (dim * 4 + 3 * 8 + 16 * 8) / 1024
    growth_kb = (rss[-1] - rss[seg - 1]) * 1024 * seg / max(len(ms) - seg, 1)
    ratio = rows[-1]["median_ms"] / rows[0]["median_ms"]
    cpu_ratio = rows[-1]["cpu_median_ms"] / rows[0]["cpu_median_ms"]
    print(f"{args.config}, {len(ms)} adds of {dim}-d descriptors, {os.cpu_count()} CPUs, BLAS "
          f"threads {args.threads or 'default'}, load average {os.getloadavg()}")
    for r in rows:
        print(f"  adds {r['adds'][0]}-{r['adds'][1]}: median {r['median_ms']:.2f} ms, "
              f"p99 {r['p99_ms']:.2f} ms, max {r['max_ms']:.1f} ms, RSS {r['rss_mb_end']:.0f} MB; "
              f"CPU median {r['cpu_median_ms']:.2f} ms, p99 {r['cpu_p99_ms']:.2f} ms")
    print(f"  last segment's median / first's: {ratio:.2f} wall, {cpu_ratio:.2f} CPU")
    print(f"  RSS growth per {seg} adds after the first segment: {growth_kb / 1024:.1f} MB; "
          f"the map stores {stored_kb * seg / 1024:.1f} MB per {seg} frames")
    out.write_text(json.dumps({"config": args.config, "dim": dim, "segment": seg,
                               "segments": rows, "median_ratio_last_first": ratio,
                               "cpu_median_ratio_last_first": cpu_ratio,
                               "blas_threads": args.threads,
                               "rss_mb_per_segment": growth_kb / 1024,
                               "stored_mb_per_segment": stored_kb * seg / 1024}, indent=2) + "\n")


def _rss_mb() -> float:
    """Resident memory of this process, MB (Linux ``/proc``)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


if __name__ == "__main__":
    main()
