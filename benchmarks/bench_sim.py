"""Simulator speed: scans per second for VLP-16 and HDL-64, single process and with workers.

The baseline, measured in the same run, is the same scan with culling switched off (every
shape within range tested against every ray, in chunks), which is what a naive vectorised
caster does.

    python benchmarks/bench_sim.py
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from seqlpd.sim import raycast
from seqlpd.sim.build import render_all
from seqlpd.sim.scene import build_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def _median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def _all_pairs(table, origin, yaw, tilt, elev, ncols):  # type: ignore[no-untyped-def]
    n = len(table)
    m = len(elev) * ncols
    return np.repeat(np.arange(n), m), np.tile(np.arange(m), n)


def main(argv: list[str] | None = None) -> None:
    """Time world building and scans, with and without culling and workers (writes no files)."""
    if _common.only_setup(__doc__, argv):
        return
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numpy {np.__version__}")
    t = time.perf_counter()
    demo = build_scene(0, 0, "demo")
    print(f"demo world + route build: {time.perf_counter() - t:.2f} s ({len(demo)} frames)")
    t = time.perf_counter()
    proc = build_scene(0, 1000)
    print(f"procedural 1000-frame world + route build: {time.perf_counter() - t:.2f} s")

    frames = list(range(0, 1000, 50))
    per = [_median_time(lambda i=i: proc.render(i), 1) for i in frames]
    vlp = float(np.median(per))
    print(f"VLP-16 scan, procedural world: median {vlp * 1000:.0f} ms "
          f"({1 / vlp:.1f} scans/s), over {len(frames)} frames")
    pts = np.median([len(proc.render(i)) for i in frames[:5]])
    print(f"  points per scan: {pts:.0f}")

    # baseline: no azimuth/elevation culling, only the range query
    orig = raycast.candidate_pairs
    raycast.candidate_pairs = _all_pairs  # type: ignore[assignment]
    try:
        base = _median_time(lambda: proc.render(frames[3]), 1)
    finally:
        raycast.candidate_pairs = orig
    cull = _median_time(lambda: proc.render(frames[3]), 3)
    print(f"culling off (baseline) {base * 1000:.0f} ms vs on {cull * 1000:.0f} ms: "
          f"{base / cull:.1f}x faster")

    hdl = build_scene(0, 200, sensor="hdl64")
    th = float(np.median([_median_time(lambda i=i: hdl.render(i), 1) for i in range(0, 200, 40)]))
    print(f"HDL-64 scan: median {th * 1000:.0f} ms ({1 / th:.1f} scans/s), "
          f"{len(hdl.render(0))} points")

    sub = build_scene(0, 120)
    for workers in (1, os.cpu_count() or 1):
        t = time.perf_counter()
        for _ in render_all(sub, workers):
            pass
        dt = time.perf_counter() - t
        print(f"120 VLP-16 frames with {workers} worker(s): {dt:.1f} s = {120 / dt:.1f} scans/s "
              f"-> 1000 frames in about {1000 / (120 / dt) / 60:.1f} min")
    t = time.perf_counter()
    for _ in render_all(demo, os.cpu_count() or 1):
        pass
    print(f"whole demo drive ({len(demo)} frames): {time.perf_counter() - t:.1f} s")


if __name__ == "__main__":
    main()
