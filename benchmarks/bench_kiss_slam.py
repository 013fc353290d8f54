"""``seqlpd slam`` against KISS-SLAM on the same simulated drives, in one run: ATE of KISS-ICP
alone, of KISS-SLAM and of ``seqlpd slam``; closures found and right (1 m / 2 degrees); time
per scan of each.

KISS-SLAM (PyPI ``kiss-slam`` 0.0.2) needs open3d and map_closures, which pin numpy below
seqlpd's, so it runs in its own environment through ``_kiss_slam_driver.py`` with its default
config, as its users run it; ``--kiss-python`` names that environment's interpreter (make one
with ``python -m venv /opt/kslam && /opt/kslam/bin/pip install kiss-slam==0.0.2``; open3d
also needs the Debian package ``libusb-1.0-0``). Each drive's scans are written once to a
temporary folder for it. Both ATEs are computed here by the same code (positions aligned by
a rigid transform, ``seqlpd.eval.trajectory``). KISS-ICP alone is the odometry of the
``seqlpd slam`` run (the same ``kiss-icp`` registration KISS-SLAM uses inside).

    python benchmarks/bench_kiss_slam.py --kiss-python /opt/kslam/bin/python \\
        --drive kitti00:702:3 --drive kitti08:704:3

KISS-SLAM registers on all cores (KISS-ICP's ``max_num_threads: 0``); ``seqlpd slam`` uses
one thread unless ``--odometry-threads`` says otherwise (repeat it to run several; one is
the only reproducible setting).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from bench_slam import parse_drive_args, seqlpd_slam_row
from verifier_criteria import parse_drive

DRIVER = Path(__file__).resolve().parent / "_kiss_slam_driver.py"
RIGHT_M, RIGHT_DEG = 1.0, 2.0


def write_scans(dataset: Any, folder: Path) -> np.ndarray:
    """Every scan of the drive as ``NNNNNN.npy``; returns the ground-truth poses."""
    for i in range(len(dataset)):
        np.save(folder / f"{i:06d}.npy", np.asarray(dataset[i].points[:, :3], np.float32))
    return np.asarray(dataset.poses, np.float64)


def right_closures(out: Any, truth: np.ndarray) -> int:
    """KISS-SLAM closures whose constraint lies within 1 m / 2 degrees of the truth.

    A closure ``(source, target, T)`` says ``K_source = K_target @ T`` for the local maps'
    key poses (``kiss_slam/slam.py`` adds it as the factor ``(source, target, T)``, as it
    adds odometry); a local map's key pose is the scan where it begins."""
    start = dict(zip(out["map_ids"].tolist(), out["map_starts"].tolist(), strict=True))
    n = 0
    for (s, t), est in zip(out["closures"], out["constraints"], strict=True):
        gt = np.linalg.inv(truth[start[int(t)]]) @ truth[start[int(s)]]
        err = np.linalg.inv(gt) @ est
        ang = np.degrees(np.arccos(np.clip((np.trace(err[:3, :3]) - 1) / 2, -1, 1)))
        n += int(np.linalg.norm(err[:3, 3]) <= RIGHT_M and ang <= RIGHT_DEG)
    return n


def kiss_slam_row(spec: str, python: str, raw: Path) -> dict[str, Any]:
    """KISS-SLAM on one drive: ATE, closures (found, right), time per scan; its own output
    (poses, closures with their constraints, times) is kept at ``raw``."""
    from seqlpd.eval.trajectory import ate_rmse
    from seqlpd.plugins.registry import build

    block = parse_drive(spec)
    dataset = build("dataset", block["type"], **block["params"])
    with tempfile.TemporaryDirectory() as tmp:
        scans = Path(tmp) / "scans"
        scans.mkdir()
        truth = write_scans(dataset, scans)
        t0 = time.perf_counter()
        log = Path(tmp) / "kiss_slam.log"
        with open(log, "w") as f:  # its optimiser prints every iteration
            done = subprocess.run([python, str(DRIVER), str(scans), str(raw)], stdout=f,
                                  stderr=subprocess.STDOUT, check=False)
        wall = time.perf_counter() - t0
        if done.returncode:
            raise RuntimeError(f"{spec}: KISS-SLAM failed ({done.returncode}):\n"
                               + "\n".join(log.read_text().splitlines()[-20:]))
        out = dict(np.load(raw))
    poses = out["poses"]
    if poses.shape != truth.shape:
        raise RuntimeError(f"{spec}: KISS-SLAM gave {poses.shape[0]} poses for "
                           f"{truth.shape[0]} scans")
    r = {"drive": spec, "n_frames": len(truth), "ate_m": ate_rmse(poses, truth),
         "n_closures": len(out["closures"]), "n_closures_right": right_closures(out, truth),
         "ms_per_scan_median": float(np.median(out["ms"])),
         "ms_per_scan_mean": float(out["ms"].mean() + 1e3 * out["final_s"] / len(truth)),
         "wall_s": wall}
    print(f"{spec}: KISS-SLAM ATE {r['ate_m']:.2f} m, {r['n_closures']} closures, "
          f"{r['n_closures_right']} right; {r['ms_per_scan_median']:.0f} ms/scan median, "
          f"{r['ms_per_scan_mean']:.0f} mean (with the final optimisation)", flush=True)
    return r


def main(argv: list[str] | None = None) -> None:
    """Both systems on each drive; print and write one row per drive."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--kiss-python", required=True, help="the KISS-SLAM environment's python")
    args, drives = parse_drive_args(ap, argv)
    if not Path(args.kiss_python).is_file():
        raise SystemExit(f"--kiss-python {args.kiss_python}: no such interpreter")
    out = _common.prepare_output(args.json or _common.RESULTS / "kiss_slam.json")
    if args.setup_only:
        return
    print(_common.machine(), flush=True)
    rows = [{"drive": d, "kiss_slam": kiss_slam_row(
                d, args.kiss_python, out.with_name(f"{out.stem}_{d.replace(':', '_')}.npz")),
             "seqlpd_slam": [seqlpd_slam_row(d, args.config, o, args.level_sigma)
                             for o in args.odometry]} for d in drives]
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
