"""``seqlpd slam`` with freed memory kept in the heap (``retain_heap``, the default) and
without, on the same drive: time per scan, the registration's time, and the kernel's share.

Each run is a fresh interpreter (so one run's heap cannot help the next), and the two
settings alternate, ``--repeats`` times each. Per setting it prints the medians over the
runs of: the loop's median ms per scan, the odometry process's median registration ms,
and the user and system CPU seconds of the run (this process and the odometry process).
It checks that both settings give the same ATE and closures.

    python benchmarks/bench_heap.py [--drive kitti05:11:3:hdl64] [--frames 300] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def one_run(drive: str, frames: int, retain: bool) -> dict[str, Any]:
    """One ``run_slam`` on the first ``frames`` scans of ``drive``, in this process."""
    from bench_slam import slam_metrics_on

    m = slam_metrics_on(drive, "demo.yaml", frames=frames, retain_heap=retain)
    usage = [resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                                 resource.RUSAGE_CHILDREN)]
    ms = m["ms_per_scan"]
    return {"retain_heap": retain, "ms_per_scan_median": ms["total"]["median"],
            "registration_ms_median": ms["odometry_compute"]["median"],
            "user_s": sum(u.ru_utime for u in usage), "system_s": sum(u.ru_stime for u in usage),
            "ate_corrected_m": m["ate_corrected_m"], "n_closures": m["n_closures"]}


def main(argv: list[str] | None = None) -> int:
    """Alternate the two settings; print one row per setting."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--drive", default="kitti05:11:3:hdl64",
                    help="NAME:SEED[:STRIDE[:SENSOR]] (default: a tuning drive)")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--child", choices=("on", "off"), help=argparse.SUPPRESS)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if args.frames < 2 or args.repeats < 1:
        ap.error(f"--frames must be >= 2 and --repeats >= 1, got {args.frames}, {args.repeats}")
    if args.child:
        print(json.dumps(one_run(args.drive, args.frames, args.child == "on")))
        return 0
    out = _common.prepare_output(args.json or _common.RESULTS / "heap.json")
    if args.setup_only:
        return 0
    print(_common.machine(f"{args.drive}, first {args.frames} scans, {args.repeats} runs each"))
    runs: list[dict[str, Any]] = []
    for _ in range(args.repeats):
        for setting in ("off", "on"):
            done = subprocess.run(
                [sys.executable, __file__, "--child", setting, "--drive", args.drive,
                 "--frames", str(args.frames)], check=True, capture_output=True, text=True)
            runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    results = {(r["ate_corrected_m"], r["n_closures"]) for r in runs}
    if len(results) != 1:
        raise SystemExit(f"the settings gave different results: {sorted(results)}")
    print(f"{'retain_heap':12s} {'ms/scan':>8s} {'registration ms':>16s} {'user s':>7s} "
          f"{'system s':>9s}")
    rows = {}
    for retain in (False, True):
        mine = [r for r in runs if r["retain_heap"] is retain]
        row = {k: float(np.median([r[k] for r in mine])) for k in (
            "ms_per_scan_median", "registration_ms_median", "user_s", "system_s")}
        rows[str(retain)] = row
        print(f"{retain!s:12s} {row['ms_per_scan_median']:8.1f} "
              f"{row['registration_ms_median']:16.1f} {row['user_s']:7.1f} "
              f"{row['system_s']:9.1f}")
    ratio = rows["True"]["ms_per_scan_median"] / rows["False"]["ms_per_scan_median"]
    print(f"retained / default, ms per scan: {ratio:.2f}; ATE and closures identical "
          f"({runs[0]['ate_corrected_m']:.3f} m, {runs[0]['n_closures']} closures)")
    out.write_text(json.dumps({"runs": runs, "medians": rows, "ratio": ratio}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
