"""Simulator output: KITTI layout, byte-identical reruns, round trip through the KITTI reader,
the cache and the registered ``sim`` dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from seqlpd.errors import InputError
from seqlpd.sim import simulate
from seqlpd.sim.scene import build_scene


def _tree_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_synth_cli_is_byte_identical_twice(tmp_path: Path) -> None:
    from seqlpd.cli.main import app

    runner = CliRunner()
    outs = []
    for name, workers in (("a", "1"), ("b", "2")):
        out = tmp_path / name
        res = runner.invoke(app, ["synth", "--seed", "7", "--frames", "10", "--out", str(out),
                                  "--workers", workers])
        assert res.exit_code == 0, res.output
        outs.append(_tree_bytes(out))
    assert outs[0] == outs[1]
    names = set(outs[0])
    assert {"poses.txt", "times.txt", "calib.txt", "world.json"} <= names
    assert {f"velodyne/{i:06d}.bin" for i in range(10)} <= names
    other = tmp_path / "c"
    runner.invoke(app, ["synth", "--seed", "8", "--frames", "10", "--out", str(other)])
    assert _tree_bytes(other)["velodyne/000000.bin"] != outs[0]["velodyne/000000.bin"]


def test_synth_cli_reports_bad_input(tmp_path: Path) -> None:
    from seqlpd.cli.main import app

    res = CliRunner().invoke(app, ["synth", "--frames", "5", "--out", str(tmp_path / "x"),
                                   "--sensor", "vlp32"])
    assert res.exit_code == 2
    assert "vlp32" in res.output and "vlp16" in res.output


def test_layout_and_lidar_poses_round_trip(tmp_path: Path) -> None:
    out = simulate(2, 6, tmp_path / "seq", workers=1)
    scene = build_scene(2, 6)
    lines = (out / "poses.txt").read_text().splitlines()
    assert len(lines) == 6 and all(len(x.split()) == 12 for x in lines)
    times = np.loadtxt(out / "times.txt")
    np.testing.assert_allclose(times, np.arange(6) * 0.1)
    calib = {ln.split(":")[0]: ln for ln in (out / "calib.txt").read_text().splitlines()}
    assert len(calib["Tr"].split()) == 13
    cam = np.tile(np.eye(4), (6, 1, 1))
    cam[:, :3, :] = np.loadtxt(out / "poses.txt").reshape(-1, 3, 4)
    tr = np.eye(4)
    tr[:3, :] = np.array(calib["Tr"].split()[1:], dtype=float).reshape(3, 4)
    np.testing.assert_allclose(np.linalg.inv(tr) @ cam @ tr, scene.poses, atol=1e-9)
    pts = np.fromfile(out / "velodyne" / "000003.bin", dtype="<f4").reshape(-1, 4)
    np.testing.assert_array_equal(pts, scene.render(3))
    meta = json.loads((out / "world.json").read_text())
    assert meta["seed"] == 2 and meta["frames"] == 6 and meta["sensor"]["beams"] == 16


def test_kitti_reader_sees_lidar_poses(tmp_path: Path) -> None:
    kitti = pytest.importorskip("seqlpd.data.kitti")
    out = simulate(2, 6, tmp_path / "seq", workers=1)
    ds = kitti.KittiOdometry(path=str(out))
    assert len(ds) == 6
    np.testing.assert_allclose(ds.poses, build_scene(2, 6).poses, atol=1e-6)
    assert ds[0].points.shape[1] >= 3


def test_refuses_a_non_empty_folder(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        simulate(0, 2, tmp_path)


def test_cache_builds_once_atomically_and_the_dataset_reads_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from seqlpd.sim.cache import cached_sequence

    monkeypatch.setenv("SEQLPD_CACHE", str(tmp_path / "cache"))
    a = cached_sequence(seed=3, frames=8, route="procedural", workers=1)
    stamp = (a / "velodyne" / "000000.bin").stat().st_mtime_ns
    b = cached_sequence(seed=3, frames=8, route="procedural", workers=1)
    assert a == b and (b / "velodyne" / "000000.bin").stat().st_mtime_ns == stamp
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".tmp")]
    pytest.importorskip("seqlpd.data.kitti")
    from seqlpd.plugins.registry import build

    ds = build("dataset", "sim", seed=3, frames=8, route="procedural")
    assert len(ds) == 8
    np.testing.assert_allclose(ds.poses, build_scene(3, 8).poses, atol=1e-6)


def test_an_interrupted_build_leaves_nothing_behind(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import seqlpd.sim.build as sim_mod
    from seqlpd.sim import cache

    monkeypatch.setenv("SEQLPD_CACHE", str(tmp_path))

    def boom(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(sim_mod, "write_metadata", boom)
    with pytest.raises(KeyboardInterrupt):
        cache.cached_sequence(seed=1, frames=3, route="procedural", workers=1)
    assert list(tmp_path.iterdir()) == []


def test_a_strided_drive_renders_only_its_scans_and_matches_the_whole_drive(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("seqlpd.data.kitti")
    from seqlpd.plugins.registry import build
    from seqlpd.sim.cache import cached_sequence, stored_stride

    monkeypatch.setenv("SEQLPD_CACHE", str(tmp_path / "cache"))
    strided = build("dataset", "sim", seed=4, frames=10, route="procedural", stride=3)
    assert stored_stride(strided.folder) == 3
    assert len(list((strided.folder / "velodyne").glob("*.bin"))) == 4  # frames 0, 3, 6, 9
    whole = cached_sequence(seed=4, frames=10, route="procedural", workers=1)
    assert whole != strided.folder and stored_stride(whole) == 1
    every = build("dataset", "sim", seed=4, frames=10, route="procedural")
    assert len(strided) == 4
    for k in range(4):
        np.testing.assert_array_equal(strided[k].points, every[3 * k].points)
    np.testing.assert_array_equal(strided.poses, every.poses[::3])
    np.testing.assert_array_equal(strided.timestamps, every.timestamps[::3])
    # once the whole drive is cached it serves every stride, read every third scan
    again = build("dataset", "sim", seed=4, frames=10, route="procedural", stride=3)
    assert again.folder == whole and len(again) == 4
    np.testing.assert_array_equal(again[3].points, strided[3].points)
    with pytest.raises(InputError, match="stride must be at least 1, got 0"):
        simulate(4, 10, tmp_path / "bad", stride=0)
