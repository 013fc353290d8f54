"""Exporters: closures.csv, g2o (checked by an independent parser) and evo's pose formats."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import InputError
from seqlpd.export import (
    read_closures_csv,
    read_g2o,
    write_closures_csv,
    write_g2o,
    write_kitti_poses,
    write_tum_poses,
)
from seqlpd.online import OnlineClosure


def _poses(n: int = 6) -> np.ndarray:
    out = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        a = 0.3 * i
        out[i, :2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        out[i, :3, 3] = [2.0 * i, np.sin(i), 0.1 * i]
    return out


def _closure(poses: np.ndarray, q: int, m: int, fitness: float) -> OnlineClosure:
    rel = np.linalg.inv(poses[m]) @ poses[q]
    return OnlineClosure(q, m, -0.5, True, False, rel, fitness)


def _quat_to_matrix(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """Independent of scipy: the textbook unit-quaternion rotation matrix."""
    n = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _parse_g2o(text: str) -> tuple[dict[int, np.ndarray], list[tuple[int, int, np.ndarray,
                                                                     np.ndarray]]]:
    """A small g2o reader written from the format description, not from seqlpd's."""
    verts, edges = {}, []
    for line in text.splitlines():
        f = line.split()
        if f and f[0] == "VERTEX_SE3:QUAT":
            t = np.eye(4)
            t[:3, 3] = [float(v) for v in f[2:5]]
            t[:3, :3] = _quat_to_matrix(*map(float, f[5:9]))
            verts[int(f[1])] = t
        elif f and f[0] == "EDGE_SE3:QUAT":
            t = np.eye(4)
            t[:3, 3] = [float(v) for v in f[3:6]]
            t[:3, :3] = _quat_to_matrix(*map(float, f[6:10]))
            upper = [float(v) for v in f[10:]]
            info = np.zeros((6, 6))
            k = 0
            for r in range(6):
                for c in range(r, 6):
                    info[r, c] = info[c, r] = upper[k]
                    k += 1
            edges.append((int(f[1]), int(f[2]), t, info))
    return verts, edges


def test_g2o_round_trip_independent_parser(tmp_path: Path) -> None:
    poses = _poses()
    closures = [_closure(poses, 5, 1, 0.8), _closure(poses, 4, 0, 0.4),
                OnlineClosure(3, 0, -2.0, False, False, None, None)]  # rejected: not written
    path = write_g2o(tmp_path / "g.g2o", closures, poses)
    verts, edges = _parse_g2o(path.read_text())
    assert sorted(verts) == list(range(6))
    for i, t in verts.items():
        np.testing.assert_allclose(t, poses[i], atol=1e-7)
    odo = [e for e in edges if e[1] == e[0] + 1]
    loops = [e for e in edges if e[1] != e[0] + 1]
    assert len(odo) == 5 and len(loops) == 2
    for i, j, t, _ in edges:  # every edge is T_i^-1 T_j of the vertices
        np.testing.assert_allclose(t, np.linalg.inv(poses[i]) @ poses[j], atol=1e-7)
    (i, j, _, info08), (_, _, _, info04) = loops
    assert (i, j) == (1, 5)  # match -> query
    np.testing.assert_allclose(info08, 2 * info04)  # information scales with fitness
    assert np.all(np.linalg.eigvalsh(info08) > 0)
    ours = read_g2o(path)
    assert len(ours.edges) == 7 and np.allclose(ours.edges[-1][3], info04)


def test_g2o_takes_information_per_edge_and_refuses_a_wrong_shape(tmp_path: Path) -> None:
    poses = _poses()
    closures = [_closure(poses, 5, 1, 0.8), _closure(poses, 4, 0, 0.4)]
    per_edge = np.stack([np.eye(6) * (k + 1) for k in range(5)])
    path = write_g2o(tmp_path / "g.g2o", closures, poses, odometry_information=per_edge,
                     loop_information=np.eye(6) * 7)
    _, edges = _parse_g2o(path.read_text())
    for i, j, _, info in edges:
        np.testing.assert_allclose(info, per_edge[i] if j == i + 1 else np.eye(6) * 7)
    with pytest.raises(InputError, match=r"odometry_information.*\(5, 6, 6\).*\(4, 6, 6\)"):
        write_g2o(tmp_path / "h.g2o", closures, poses, odometry_information=per_edge[:4])
    with pytest.raises(InputError, match="loop_information"):
        write_g2o(tmp_path / "h.g2o", closures, poses, loop_information=np.full((6, 6), np.nan))
    assert not (tmp_path / "h.g2o").exists()


def test_closures_csv_round_trip(tmp_path: Path) -> None:
    poses = _poses()
    closures = [_closure(poses, 5, 1, 0.8), OnlineClosure(3, 0, -2.0, False, True, None, None)]
    back = read_closures_csv(write_closures_csv(tmp_path / "c.csv", closures))
    assert [(c.query, c.match, c.accepted, c.reverse) for c in back] == [(5, 1, True, False),
                                                                         (3, 0, False, True)]
    np.testing.assert_allclose(back[0].relative_pose, closures[0].relative_pose, atol=1e-8)
    assert back[1].relative_pose is None
    header = (tmp_path / "c.csv").read_text().splitlines()[0]
    assert header.startswith("query,match,score,accepted,reverse,fitness,r00")


def test_kitti_and_tum_pose_files(tmp_path: Path) -> None:
    poses = _poses()
    k = np.loadtxt(write_kitti_poses(tmp_path / "k.txt", poses))
    assert k.shape == (6, 12)
    np.testing.assert_allclose(k.reshape(6, 3, 4), poses[:, :3], atol=1e-8)
    ts = np.arange(6) * 0.1 + 1000.0
    tum = np.loadtxt(write_tum_poses(tmp_path / "t.txt", poses, ts))
    assert tum.shape == (6, 8)
    np.testing.assert_allclose(tum[:, 0], ts)
    for row, p in zip(tum, poses, strict=True):
        np.testing.assert_allclose(_quat_to_matrix(*row[4:8]), p[:3, :3], atol=1e-7)
        np.testing.assert_allclose(row[1:4], p[:3, 3], atol=1e-7)


def test_bad_poses_rejected(tmp_path: Path) -> None:
    poses = _poses()
    poses[2, 0, 3] = np.nan
    with pytest.raises(InputError, match="pose 2 holds NaN"):
        write_kitti_poses(tmp_path / "k.txt", poses)
    with pytest.raises(InputError, match="timestamps of shape"):
        write_tum_poses(tmp_path / "t.txt", _poses(), np.zeros(3))
    assert not (tmp_path / "k.txt").exists()
