"""``seqlpd slam`` end to end on the built-in drive: KISS-ICP odometry, verified closures, a
corrected trajectory closer to the truth than the odometry's, and every file written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from seqlpd.cli.main import app

runner = CliRunner()


def test_frames_must_be_positive(tmp_path: Path) -> None:
    pytest.importorskip("gtsam", reason="seqlpd slam needs GTSAM: pip install 'seqlpd[slam]'")
    res = runner.invoke(app, ["slam", "--frames", "0", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and "--frames must be at least 1, got 0" in res.output
    assert not (tmp_path / "r").exists()


@pytest.mark.slow  # about 5 minutes: KISS-ICP and GICP on every scan of the demo drive
def test_slam_corrects_the_demo_drive(tmp_path: Path) -> None:
    pytest.importorskip("gtsam", reason="seqlpd slam needs GTSAM: pip install 'seqlpd[slam]'")
    pytest.importorskip("kiss_icp", reason="seqlpd slam needs KISS-ICP: pip install "
                                           "'seqlpd[slam]'")
    res = runner.invoke(app, ["slam", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    run = tmp_path / "demo_seqlpd_scancontext_slam" / "latest"
    m = json.loads((run / "metrics.json").read_text())
    assert m["n_closures"] > 50
    assert m["odometry"] == {"registration": "kiss-icp", "max_range_m": 100.0,
                             "voxel_size_m": 1.5, "max_points_per_voxel": 10, "threads": 1,
                             "process": True, "reproducible": True, "retain_heap": True}
    assert m["n_closures_right"] >= 0.9 * m["n_closures"]
    assert m["ate_corrected_m"] < 0.75 * m["ate_odometry_m"], m
    corrected = np.loadtxt(run / "poses_corrected.txt")
    assert corrected.shape == (m["n_frames"], 12)
    assert (run / "poses_odometry.tum").is_file() and (run / "pose_graph.g2o").is_file()
    assert (run / "trajectories.png").stat().st_size > 10_000


def test_the_cli_level_prior_is_the_library_default() -> None:
    from seqlpd.cli import slam
    from seqlpd.slam.pose_graph import (
        DEVIATION_MAX_DRIFT,
        LEVEL_MIN_DRIFT,
        LEVEL_SIGMA,
        ODOMETRY_DEVIATION,
    )

    assert slam.LEVEL_SIGMA == LEVEL_SIGMA
    assert slam.LEVEL_MIN_DRIFT == LEVEL_MIN_DRIFT
    assert slam.ODOMETRY_DEVIATION == ODOMETRY_DEVIATION
    assert slam.LEVEL_MIN_DRIFT == DEVIATION_MAX_DRIFT  # the CLI passes it as the gate
    from seqlpd.slam.kiss import SLAM_MAX_POINTS_PER_VOXEL, SLAM_VOXEL_SIZE

    assert (slam.VOXEL_SIZE, slam.MAX_POINTS_PER_VOXEL) == (SLAM_VOXEL_SIZE,
                                                           SLAM_MAX_POINTS_PER_VOXEL)
