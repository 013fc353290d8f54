"""Loop ground truth, direction tags, training tuples and the ``seqlpd gt`` command."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from seqlpd.cli import data as cli_data
from seqlpd.cli.common import SeqlpdGroup
from seqlpd.data.groundtruth import (
    camera_ground_plane,
    evaluation_neighbours,
    loop_ground_truth,
    read_kitti_poses,
    training_tuples,
)
from seqlpd.data.poses import write_kitti_poses
from seqlpd.errors import InputError

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def out_and_back(n: int = 100) -> np.ndarray:
    """Drive 0..99 m along x, then back along the same road 2 m to the side."""
    x = np.r_[np.arange(n, dtype=float), np.arange(n - 1, -1, -1, dtype=float)]
    y = np.r_[np.zeros(n), np.full(n, 2.0)]
    return np.c_[x, y]


def test_reverse_revisit_found_and_tagged() -> None:
    gt = loop_ground_truth(out_and_back(), radius=3.0, min_gap_frames=20)
    q, m = gt.pairs.T
    assert (q > m).all() and len(gt.pairs) > 0
    assert gt.reverse.all()
    np.testing.assert_allclose(gt.distance, np.linalg.norm(
        out_and_back()[q] - out_and_back()[m], axis=1))
    assert gt.distance.max() <= 3.0
    # frames 100..189 come back within 3 m of a frame at least 20 earlier
    assert gt.query_has_loop[:100].sum() == 0
    assert gt.n_loop_frames == int(gt.query_has_loop.sum()) > 80


def test_same_direction_with_poses() -> None:
    n = 60
    poses = np.tile(np.eye(4), (2 * n, 1, 1))
    poses[:, 0, 3] = np.r_[np.arange(n), np.arange(n)]  # the same lap twice
    gt = loop_ground_truth(poses, radius=1.5, min_gap_frames=10)
    assert len(gt.pairs) and not gt.reverse.any()
    assert set(gt.pairs[:, 0] - gt.pairs[:, 1]) <= {n - 1, n, n + 1}
    turned = poses.copy()
    turned[n:, :2, :2] = [[-1, 0], [0, -1]]  # second lap facing backwards
    assert loop_ground_truth(turned, radius=1.5, min_gap_frames=10).reverse.all()


def test_gaps_in_frames_and_seconds() -> None:
    pos = out_and_back()
    t = np.arange(200) * 0.1
    gt = loop_ground_truth(pos, radius=3.0, min_gap_frames=0, min_gap_seconds=15.0,
                           timestamps=t)
    assert (t[gt.pairs[:, 0]] - t[gt.pairs[:, 1]] >= 15.0).all()
    loose = loop_ground_truth(pos, radius=3.0, min_gap_frames=0)
    assert len(loose.pairs) > len(gt.pairs)
    with pytest.raises(InputError, match="min_gap_seconds needs timestamps"):
        loop_ground_truth(pos, min_gap_seconds=1.0)


def test_is_match_is_vectorised_and_agrees_with_pairs() -> None:
    gt = loop_ground_truth(out_and_back(), radius=3.0, min_gap_frames=20)
    assert gt.is_match(gt.pairs[:, 0], gt.pairs[:, 1]).all()
    assert not gt.is_match(np.array([150, 10, 190]), np.array([0, 5, 180])).any()
    with pytest.raises(InputError):
        gt.is_match(np.array([500]), np.array([0]))


def test_bad_shapes() -> None:
    with pytest.raises(InputError, match="got shape"):
        loop_ground_truth(np.zeros((5, 5)))
    with pytest.raises(InputError, match="NaN"):
        loop_ground_truth(np.array([[0.0, 0.0], [np.nan, 1.0]]))


def test_training_tuples_and_neighbours() -> None:
    pos = np.c_[np.arange(0, 200, 5.0), np.zeros(40)]
    tt = training_tuples(pos, 10.0, 50.0)
    assert list(tt.positives[10]) == [8, 9, 11, 12]
    neg = tt.negatives(10)
    assert (np.abs(pos[neg, 0] - pos[10, 0]) > 50).all() and len(neg) == 40 - 21
    s = tt.sample_negatives(10, 5, np.random.default_rng(0))
    assert len(set(s)) == 5 and set(s) <= set(neg)
    nb = evaluation_neighbours(pos, pos[[0, 20]] + [0, 24.9], radius=25.0)
    assert list(nb[0]) == [0] and list(nb[1]) == [20]


def test_real_kitti_00_ground_truth() -> None:
    path = SHARED / "kitti_poses" / "00.txt"
    if not path.is_file():
        pytest.skip(f"real data not found at {path}")
    pos, heading = camera_ground_plane(read_kitti_poses(path))
    assert pos.shape == (4541, 2)
    gt = loop_ground_truth(pos, headings=heading, radius=4.0, min_gap_frames=50)
    assert gt.n_loop_frames == 791
    assert len(gt.pairs) == 10306
    # 00 revisits mostly in the same direction; 08 revisits only in reverse
    assert gt.reverse.mean() < 0.05
    p8, h8 = camera_ground_plane(read_kitti_poses(SHARED / "kitti_poses" / "08.txt"))
    assert loop_ground_truth(p8, headings=h8).reverse.mean() > 0.9


def _app() -> typer.Typer:
    app = typer.Typer(cls=SeqlpdGroup)  # what turns seqlpd errors into exit 2
    cli_data.register(app)

    @app.callback()
    def _cb() -> None:
        """Group, so that ``gt`` is a subcommand."""

    return app


def test_cli_gt_on_bare_camera_poses(tmp_path: Path) -> None:
    # camera frame: x right, z forward; the ground plane is x-z
    lidar_like = out_and_back()
    cam = np.tile(np.eye(4), (len(lidar_like), 1, 1))
    cam[:, 0, 3], cam[:, 2, 3] = lidar_like[:, 1], lidar_like[:, 0]
    cam[:, 1, 3] = np.linspace(0, 30, len(cam))  # height (y) must not matter
    cam[100:, 0, 0] = cam[100:, 2, 2] = -1.0  # heading reversed on the way back
    write_kitti_poses(tmp_path / "poses.txt", cam)
    out = tmp_path / "pairs.csv"
    res = CliRunner().invoke(_app(), ["gt", str(tmp_path / "poses.txt"), "--out", str(out),
                                      "--radius", "3", "--min-gap-frames", "20"])
    assert res.exit_code == 0, res.output
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["query", "match", "distance", "direction"]
    assert len(rows) > 1 and {r[3] for r in rows[1:]} == {"reverse"}
    assert all(int(r[0]) > int(r[1]) for r in rows[1:])


def test_cli_gt_bad_input_exits_2(tmp_path: Path) -> None:
    (tmp_path / "bad.txt").write_text("1 2 3\n")
    res = CliRunner().invoke(_app(), ["gt", str(tmp_path / "bad.txt"), "--out",
                                      str(tmp_path / "o.csv")])
    assert res.exit_code == 2
    assert "bad.txt: line 1 has 3 numbers" in res.output
