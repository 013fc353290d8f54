"""``seqlpd slam`` on simulated drives: KISS-ICP alone (the odometry of the same run) against
the corrected trajectory, closures found and right (1 m / 2 degrees), time per scan.

Each drive is ``NAME:SEED[:STRIDE[:SENSOR]]``, e.g. ``kitti00:702:3:vlp16`` (every third
scan, about 3 m apart). KISS-SLAM runs beside it in ``bench_kiss_slam.py`` (its own environment).

    python benchmarks/bench_slam.py --drive kitti00:702:3 --drive kitti08:704:3

``--odometry-threads 2`` (repeatable) gives KISS-ICP more threads: faster, not reproducible
bit for bit. ``--odometry threads=1,voxel_size=1,max_points_per_voxel=20`` (repeatable)
runs one more odometry variant per drive; its keys are ``run_slam``'s.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from verifier_criteria import parse_drive

#: ``run_slam``'s odometry settings a variant may set, and their types
ODOMETRY = {"threads": int, "voxel_size": float, "max_points_per_voxel": int}


def odometry_variant(spec: str) -> dict[str, Any]:
    """``threads=2,voxel_size=1.5`` -> ``{"threads": 2, "voxel_size": 1.5}``."""
    out: dict[str, Any] = {}
    for item in spec.split(","):
        key, eq, value = item.partition("=")
        if not eq or key not in ODOMETRY:
            raise ValueError(f"expected KEY=VALUE with KEY in {sorted(ODOMETRY)}, got {item!r}")
        out[key] = ODOMETRY[key](value)
    return out


def map_settings(odometry: dict[str, Any]) -> dict[str, Any]:
    """The KISS-ICP map settings a variant sets, as ``run_slam`` keywords (the rest keep
    ``run_slam``'s defaults)."""
    return {k: odometry[k] for k in ("voxel_size", "max_points_per_voxel") if k in odometry}


def parse_drive_args(ap: argparse.ArgumentParser, argv: list[str] | None, *,
                     level_sigma: bool = True) -> tuple[argparse.Namespace, list[str]]:
    """Add ``--drive``, ``--config``, ``--json``, the odometry options, ``--level-sigma``
    (unless ``level_sigma`` is False: a script that sets the prior its own way) and
    ``--setup-only``, parse ``argv``, and check every drive spec before any work; returns
    the arguments and the drives."""
    ap.add_argument("--drive", action="append", default=None, help="NAME:SEED[:STRIDE[:SENSOR]]")
    ap.add_argument("--config", default="demo.yaml")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--odometry-threads", type=int, action="append", default=None,
                    help="KISS-ICP threads of seqlpd slam; repeat to run each (default 1, "
                    "the reproducible setting)")
    ap.add_argument("--odometry", action="append", default=None, metavar="KEY=VALUE,...",
                    help=f"one odometry variant of seqlpd slam (keys: {', '.join(ODOMETRY)}); "
                    "repeat to run each")
    if level_sigma:
        ap.add_argument("--level-sigma", type=float, default=None, metavar="RAD",
                        help="seqlpd slam's level prior, radians (0: off; default: "
                        "run_slam's, seqlpd.slam.pose_graph.LEVEL_SIGMA)")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if getattr(args, "level_sigma", None) is not None and args.level_sigma < 0:
        ap.error(f"--level-sigma must be >= 0, got {args.level_sigma}")
    if args.odometry_threads and min(args.odometry_threads) < 1:
        ap.error(f"--odometry-threads must be >= 1, got {args.odometry_threads}")
    variants = [{"threads": t} for t in args.odometry_threads or []]
    for spec in args.odometry or []:
        try:
            variants.append(odometry_variant(spec))
        except ValueError as exc:
            ap.error(f"--odometry {spec!r}: {exc}")
    args.odometry = variants or [{"threads": 1}]
    drives = args.drive or ["demo:701"]
    for d in drives:
        parse_drive(d)
    return args, drives


def slam_metrics_on(spec: str, config: str, **run: Any) -> dict[str, Any]:
    """``run_slam``'s metrics for ``config`` on the drive ``spec``, with no progress bar or
    plots, its results folder thrown away; ``run`` goes to ``run_slam``."""
    from seqlpd.config.loader import load_config
    from seqlpd.slam.run import run_slam

    _, cfg = load_config(config)
    cfg["dataset"] = parse_drive(spec)
    cfg["runtime"] = {"progress": False, "plots": False}
    with tempfile.TemporaryDirectory() as tmp:
        _, m = run_slam(cfg, None, Path(tmp), **run)
    return m


def seqlpd_slam_row(spec: str, config: str, odometry: dict[str, Any] | None = None,
                    level_sigma: float | None = None) -> dict[str, Any]:
    """``seqlpd slam``'s loop on one drive with the ``odometry`` settings (default: one
    thread, ``run_slam``'s map) and ``level_sigma`` (None: ``run_slam``'s default; 0: off):
    ATEs, closures, time per scan (printed too)."""
    odometry = {"threads": 1, **(odometry or {})}
    threads = odometry["threads"]
    from seqlpd.slam.pose_graph import LEVEL_SIGMA

    sigma = LEVEL_SIGMA if level_sigma is None else level_sigma
    m = slam_metrics_on(spec, config, odometry_threads=threads, level_sigma=sigma or None,
                        **map_settings(odometry))
    ms = m["ms_per_scan"]
    r = {"drive": spec, "odometry_threads": threads, "odometry": m["odometry"],
         "level_sigma": sigma,
         **{k: m[k] for k in (
        "n_frames", "n_closures", "n_closures_right", "ate_odometry_m", "ate_corrected_m",
        "wall_s", "ate_by_axis_m")}, "ms_per_scan_median": ms["total"]["median"],
        "ms_per_scan_mean": ms["total"]["mean"], "ms_per_scan_by_stage": ms,
        "pose_graph": m["pose_graph"]}
    axes = r["ate_by_axis_m"]
    o = m["odometry"]
    print(f"{spec} ({threads} odometry thread{'s' if threads > 1 else ''}, voxel "
          f"{o['voxel_size_m']:g} m, {o['max_points_per_voxel']} points per voxel, level prior "
          f"{sigma:g} rad): "
          f"{r['n_frames']} scans, ATE KISS-ICP {r['ate_odometry_m']:.2f} m, "
          f"seqlpd slam {r['ate_corrected_m']:.2f} m (planar "
          f"{axes['odometry']['planar']:.2f} -> {axes['corrected']['planar']:.2f} m, "
          f"vertical {axes['odometry']['vertical']:.2f} -> "
          f"{axes['corrected']['vertical']:.2f} m); {r['n_closures']} closures, "
          f"{r['n_closures_right']} right; {r['ms_per_scan_median']:.0f} ms/scan median, "
          f"{r['ms_per_scan_mean']:.0f} mean (registration {ms['odometry_compute']['median']:.0f}"
          f", detector {ms['detector']['median']:.0f} ms median); level sigma in use "
          f"{m['pose_graph']['level_sigma_in_use']}", flush=True)
    return r


def main(argv: list[str] | None = None) -> None:
    """Run ``seqlpd slam``'s loop on each drive; print and write one row per drive."""
    args, drives = parse_drive_args(argparse.ArgumentParser(
        description=(__doc__ or "").splitlines()[0]), argv)
    out = _common.prepare_output(args.json or _common.RESULTS / "slam.json")
    if args.setup_only:
        return
    print(_common.machine(), flush=True)
    rows = [seqlpd_slam_row(spec, args.config, o, args.level_sigma)
            for spec in drives for o in args.odometry]
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
