"""``seqlpd slam``: odometry, verified closures and a pose graph over a dataset."""

from __future__ import annotations

from pathlib import Path

import typer

#: seqlpd.slam.pose_graph.LEVEL_SIGMA, spelled out so that the CLI starts without pydantic and
#: NumPy (tests/test_slam_cli.py holds the two equal)
LEVEL_SIGMA = 0.05
LEVEL_MIN_DRIFT = 0.0004
ODOMETRY_DEVIATION = 0.25
#: seqlpd.slam.kiss.SLAM_VOXEL_SIZE and SLAM_MAX_POINTS_PER_VOXEL, spelled out for the same
#: reason (the same test holds them equal)
VOXEL_SIZE = 1.5
MAX_POINTS_PER_VOXEL = 10


def slam_cmd(
    config: str = typer.Argument("demo.yaml", help="pipeline YAML (path or built-in name); "
                                 "its verifier is gicp unless it names one"),
    data: str | None = typer.Option(None, "--data", help="dataset path, overrides the config"),
    out: Path = typer.Option(Path("results"), "--out", help="results root folder"),
    frames: int | None = typer.Option(None, "--frames", help="only the first N scans"),
    max_range: float = typer.Option(100.0, "--max-range", help="odometry: farthest point used, "
                                    "metres"),
    odometry_process: bool = typer.Option(
        True, "--odometry-process/--inline-odometry", help="register scans in a child "
        "process beside the detector, or in this one (same poses either way)"),
    odometry_threads: int = typer.Option(
        1, "--odometry-threads", min=1, help="KISS-ICP registration threads; above 1 is "
        "faster but not reproducible bit for bit (its parallel sums follow thread timing)"),
    voxel_size: float = typer.Option(
        VOXEL_SIZE, "--voxel-size", min=0.01, help="odometry: KISS-ICP's map voxel, metres "
        "(KISS-ICP's own default is max-range / 100)"),
    max_points_per_voxel: int = typer.Option(
        MAX_POINTS_PER_VOXEL, "--max-points-per-voxel", min=1, help="odometry: points "
        "KISS-ICP keeps per map voxel (its own default is 20; fewer register faster)"),
    level_sigma: float = typer.Option(
        LEVEL_SIGMA, "--level-sigma", min=0.0, help="radians: pose-graph prior that the "
        "sensor's up axis stays near the first scan's, as on a ground vehicle; 0 turns it "
        "off (handheld or aerial sensors)"),
    level_min_drift: float = typer.Option(
        LEVEL_MIN_DRIFT, "--level-min-drift", min=0.0, help="radians per square root of a "
        "scan: the level prior is dropped once the loops show the odometry tilting slower "
        "than this (0: keep it whatever the rate)"),
    odometry_deviation: float = typer.Option(
        ODOMETRY_DEVIATION, "--odometry-deviation", min=0.0, help="metres: a scan whose "
        "motion departs from the scan before's by more than this gets a weaker odometry "
        "edge, where failed registrations lie, once the loops show the odometry tilting "
        "slower than 0.0004 rad per square root of a scan (0: every edge the same)"),
) -> None:
    """KISS-ICP odometry, seqlpd's verified closures and a GTSAM pose graph; writes the
    corrected and the odometry trajectories under OUT/<name>_slam/<timestamp>/."""
    from seqlpd.slam.run import run_slam

    folder, m = run_slam(config, data, out, frames=frames, max_range=max_range,
                          odometry_process=odometry_process,
                          odometry_threads=odometry_threads, voxel_size=voxel_size,
                          max_points_per_voxel=max_points_per_voxel,
                          level_sigma=level_sigma or None,
                          level_min_drift=level_min_drift or None,
                          odometry_deviation=odometry_deviation or None,
                          deviation_max_drift=LEVEL_MIN_DRIFT)
    ate = ""
    if "ate_corrected_m" in m:
        ate = (f"; ATE odometry {m['ate_odometry_m']:.2f} m, corrected "
               f"{m['ate_corrected_m']:.2f} m")
    typer.echo(f"{m['n_closures']} verified closures over {m['n_frames']} scans, "
               f"{m['ms_per_scan']['total']['median']:.0f} ms/scan median{ate}; "
               f"results in {folder}")


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("slam")(slam_cmd)
