"""Scan file readers: .bin, .pcd, .ply, .npy, their bad inputs, and the real fixtures."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from seqlpd.data.formats import read_bin, read_npy, read_pcd, read_points
from seqlpd.data.ply import read_ply
from seqlpd.errors import DataError

FIXTURES = Path(__file__).resolve().parent / "data"
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"

PCD_HEADER = ("# .PCD v0.7\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {type}\n"
              "COUNT {count}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
              "DATA {mode}\n")


def _pcd(path: Path, pts: np.ndarray, mode: str = "binary", fields: str = "x y z intensity",
         trailing: bytes = b"") -> Path:
    k = len(fields.split())
    head = PCD_HEADER.format(fields=fields, size=" ".join(["4"] * k), type=" ".join(["F"] * k),
                             count=" ".join(["1"] * k), n=len(pts), mode=mode)
    if mode == "binary":
        body = pts.astype("<f4").tobytes()
    else:
        body = "".join(" ".join(f"{v:.6f}" for v in row) + "\n" for row in pts).encode()
    path.write_bytes(head.encode() + body + trailing)
    return path


def test_bin_round_trip(tmp_path: Path) -> None:
    pts = np.random.default_rng(1).normal(size=(100, 4)).astype(np.float32)
    pts.tofile(tmp_path / "a.bin")
    np.testing.assert_array_equal(read_bin(tmp_path / "a.bin"), pts)


def test_truncated_bin_names_file_and_sizes(tmp_path: Path) -> None:
    f = tmp_path / "t.bin"
    f.write_bytes(np.zeros(10, np.float32).tobytes() + b"\x01\x02")
    with pytest.raises(DataError, match=r"t\.bin: truncated.*42 bytes.*16 bytes"):
        read_bin(f)


def test_empty_bin_is_an_error(tmp_path: Path) -> None:
    f = tmp_path / "e.bin"
    f.write_bytes(b"")
    with pytest.raises(DataError, match=r"e\.bin: empty scan"):
        read_bin(f)


def test_nan_points_are_dropped_and_counted(tmp_path: Path, caplog: pytest.LogCaptureFixture
                                            ) -> None:
    pts = np.ones((10, 4), np.float32)
    pts[2, 0] = np.nan
    pts[5, 3] = np.inf
    pts.tofile(tmp_path / "n.bin")
    with caplog.at_level(logging.WARNING):
        out = read_bin(tmp_path / "n.bin")
    assert out.shape == (8, 4)
    assert "dropped 2 of 10 points" in caplog.text and "n.bin" in caplog.text


def test_all_nan_scan_is_empty(tmp_path: Path) -> None:
    np.full((5, 4), np.nan, np.float32).tofile(tmp_path / "nan.bin")
    with pytest.raises(DataError, match="all 5 points were NaN"):
        read_bin(tmp_path / "nan.bin")


@pytest.mark.parametrize("mode", ["binary", "ascii"])
def test_pcd_round_trip(tmp_path: Path, mode: str) -> None:
    pts = np.random.default_rng(2).normal(size=(50, 4)).astype(np.float32)
    out = read_pcd(_pcd(tmp_path / "c.pcd", pts, mode))
    np.testing.assert_allclose(out, pts, atol=1e-5)


def test_pcd_reads_declared_points_and_logs_trailing(tmp_path: Path,
                                                      caplog: pytest.LogCaptureFixture) -> None:
    pts = np.arange(40, dtype=np.float32).reshape(10, 4)
    with caplog.at_level(logging.INFO):
        out = read_pcd(_pcd(tmp_path / "p.pcd", pts, trailing=b"\0" * 37))
    assert out.shape == (10, 4)
    assert "ignored 37 bytes of trailing data" in caplog.text


def test_pcd_unknown_field_layout(tmp_path: Path) -> None:
    f = _pcd(tmp_path / "u.pcd", np.zeros((3, 3), np.float32), fields="a b c")
    with pytest.raises(DataError, match=r"u\.pcd: unknown PCD field layout \(FIELDS a b c"):
        read_pcd(f)
    raw = f.read_bytes().replace(b"SIZE 4 4 4", b"SIZE 4 4")
    f.write_bytes(raw)
    with pytest.raises(DataError, match="unknown PCD field layout"):
        read_pcd(f)


def test_pcd_truncated_and_compressed(tmp_path: Path) -> None:
    f = _pcd(tmp_path / "t.pcd", np.ones((10, 4), np.float32))
    f.write_bytes(f.read_bytes()[:-5])
    with pytest.raises(DataError, match=r"t\.pcd: truncated PCD"):
        read_pcd(f)
    g = _pcd(tmp_path / "z.pcd", np.ones((2, 4), np.float32), mode="binary_compressed")
    with pytest.raises(DataError, match="binary_compressed"):
        read_pcd(g)


def test_pcd_extra_fields_are_skipped(tmp_path: Path) -> None:
    pts = np.random.default_rng(3).normal(size=(20, 5)).astype(np.float32)
    out = read_pcd(_pcd(tmp_path / "r.pcd", pts, fields="x y z ring intensity"))
    np.testing.assert_allclose(out, pts[:, [0, 1, 2, 4]], atol=1e-6)


def test_ply_ascii_and_binary(tmp_path: Path) -> None:
    pts = np.random.default_rng(4).normal(size=(30, 3)).astype(np.float32)
    head = "ply\nformat {fmt} 1.0\nelement vertex 30\nproperty float x\nproperty float y\n" \
           "property float z\nelement face 0\nproperty list uchar int vertex_indices\n" \
           "end_header\n"
    (tmp_path / "a.ply").write_text(head.format(fmt="ascii")
                                    + "".join(f"{a} {b} {c}\n" for a, b, c in pts))
    (tmp_path / "b.ply").write_bytes(head.format(fmt="binary_big_endian").encode()
                                     + pts.astype(">f4").tobytes())
    np.testing.assert_allclose(read_ply(tmp_path / "a.ply"), pts, atol=1e-6)
    np.testing.assert_array_equal(read_ply(tmp_path / "b.ply"), pts)
    (tmp_path / "c.ply").write_bytes(head.format(fmt="binary_little_endian").encode() + b"\0")
    with pytest.raises(DataError, match=r"c\.ply: truncated PLY"):
        read_ply(tmp_path / "c.ply")


def test_npy(tmp_path: Path) -> None:
    pts = np.random.default_rng(5).normal(size=(7, 3))
    np.save(tmp_path / "a.npy", pts)
    np.testing.assert_allclose(read_npy(tmp_path / "a.npy"), pts.astype(np.float32))
    np.save(tmp_path / "b.npy", np.zeros((3, 3, 3)))
    with pytest.raises(DataError, match=r"b\.npy: expected a numeric \(N, 3\)"):
        read_npy(tmp_path / "b.npy")
    with pytest.raises(DataError, match=r"unsupported scan format '.xyz'"):
        read_points(tmp_path / "a.xyz")


def test_fixture_kitti_scan() -> None:
    pts = read_points(FIXTURES / "kitti00_000000_4096.bin")
    assert pts.shape == (4096, 4)
    r = np.linalg.norm(pts[:, :2], axis=1)
    assert 2.0 < np.median(r) < 40.0  # a real street scan, not zeros
    assert pts[:, 3].min() >= 0.0 and pts[:, 3].max() <= 1.0


def test_fixture_organised_vlp16_pcd(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO):
        pts = read_pcd(FIXTURES / "vlp16_16line_first3200.pcd")
    assert pts.shape == (3200 - 444, 4)
    assert "dropped 444 of 3200" in caplog.text
    assert "ignored 100 bytes" in caplog.text


@pytest.mark.parametrize("name", ["16line.pcd", "16line_1.pcd"])
def test_real_lidar_iris_pcds(name: str, caplog: pytest.LogCaptureFixture) -> None:
    path = SHARED / "lidar_iris" / name
    if not path.is_file():
        pytest.skip(f"real data not found at {path}")
    raw = path.read_bytes()
    start = raw.find(b"DATA binary\n") + len(b"DATA binary\n")
    declared = np.frombuffer(raw[start:start + 32000 * 16], dtype="<f4").reshape(-1, 4)
    n_nan = int((~np.isfinite(declared).all(axis=1)).sum())
    with caplog.at_level(logging.INFO):
        pts = read_pcd(path)
    assert n_nan > 1000  # organised scan: beams without return are NaN
    assert pts.shape == (32000 - n_nan, 4)
    assert f"dropped {n_nan} of 32000 points" in caplog.text
    assert "ignored 3908 bytes of trailing data" in caplog.text
    assert np.isfinite(pts).all()
    # VLP-16: 16 beams over +/-15 degrees
    elev = np.degrees(np.arctan2(pts[:, 2], np.linalg.norm(pts[:, :2], axis=1)))
    assert -16.5 < elev.min() < -14 and 14 < elev.max() < 16.5


@pytest.mark.parametrize("name,data", [
    ("size.pcd", b"VERSION .7\nFIELDS x y z\nSIZE 4 x 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n"
                 b"HEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"),
    ("count.ply", b"ply\nformat ascii 1.0\nelement vertex two\nproperty float x\n"
                  b"property float y\nproperty float z\nend_header\n1 2 3\n"),
    ("noname.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float\n"
                   b"property float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n"),
])
def test_malformed_headers_are_data_errors_naming_the_file(tmp_path: Path, name: str,
                                                           data: bytes) -> None:
    from seqlpd.data.formats import read_points
    from seqlpd.errors import DataError

    f = tmp_path / name
    f.write_bytes(data)
    with pytest.raises(DataError, match=rf"{name}: malformed"):
        read_points(f)
    folder = tmp_path / "scan.bin"
    folder.mkdir()
    with pytest.raises(DataError, match="a folder, not a scan file"):
        read_points(folder)
