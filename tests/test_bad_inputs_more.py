"""More bad inputs, each a named error (or, for M2DP's tiny and huge clouds, the right answer)
and nothing written: checkpoints without a known architecture, timestamps that only look like
numbers, NaN thresholds and booleans for numbers, junk scans and poses, an all-NaN scan in an
offline run, ``--out`` pointing at a folder, and the CLI's one-line errors and ``--debug``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer
import yaml
from typer.testing import CliRunner

from seqlpd.cli.main import app
from seqlpd.errors import ConfigError, DataError, InputError
from tests.online_helpers import detector


def _cli(*args: str, env: dict[str, str] | None = None) -> Any:
    return CliRunner().invoke(app, list(args), env=env)


def _lines(output: str) -> list[str]:
    return [ln for ln in output.splitlines() if ln.strip()]


def test_m2dp_of_denormal_tiny_and_huge_clouds_is_the_metric_one() -> None:
    from seqlpd.descriptors.m2dp import M2DP

    m2dp = M2DP()
    # Multiples of 2**-10: still exact as denormals once scaled by 2**-1060.
    cloud = np.round(np.random.default_rng(0).normal(size=(400, 3)) * 1024) / 1024
    ref = m2dp.describe([cloud])[0]
    for scale in (2.0**-1060, 2.0**-600, 1e-45, 1e40, 2.0**900):
        np.testing.assert_allclose(m2dp.describe([cloud * scale])[0], ref, atol=1e-6,
                                   err_msg=f"scale {scale:g}")
    jitter = np.random.default_rng(1).normal(size=(200, 3)) * 1e-310
    assert np.isfinite(m2dp.describe([jitter])).all()
    with pytest.raises(InputError, match="all 200 points of the cloud coincide"):
        m2dp.describe([1.0 + jitter * 1e10])  # within 1e-300 of each other


@pytest.mark.parametrize("entries,pattern", [
    ({"architecture": None}, "has no 'architecture' entry; valid: pointnetvlad"),
    ({"architecture": "lpd_lite"}, r"architecture 'lpd_lite'.*did you mean 'lpd_light'"),
    ({"state_dict": None}, "'state_dict' is missing"),
    ({"arch_params": {"output_dim": 16, "widht": 3}}, "arch_params .* do not fit .*'widht'"),
])
def test_a_checkpoint_without_a_known_architecture_is_a_data_error(
        tmp_path: Path, entries: dict[str, Any], pattern: str) -> None:
    torch = pytest.importorskip("torch")
    from seqlpd.nn.checkpoint import build_model, load_checkpoint, save_checkpoint
    from seqlpd.plugins.registry import build

    small = {"output_dim": 16, "clusters": 4}
    good = save_checkpoint(tmp_path / "good.pt", build_model("lpd_light", **small),
                           "lpd_light", small)
    raw = torch.load(good, weights_only=True)
    raw.update(entries)
    bad = tmp_path / "bad.pt"
    torch.save({k: v for k, v in raw.items() if v is not None}, bad)
    with pytest.raises(DataError, match=rf"checkpoint {bad}.*{pattern}"):
        load_checkpoint(bad)
    desc = build("descriptor", "lpd_light", weights=str(bad), output_dim=16, device="cpu")
    with pytest.raises(DataError, match=pattern):
        desc.describe([np.random.default_rng(0).normal(size=(100, 3))])


def test_timestamps_that_only_look_like_numbers_are_refused() -> None:
    det = detector()
    pts = np.random.default_rng(0).normal(size=(200, 3)).astype(np.float32)
    for bad, what in (("12.5", "str '12.5'"), (True, "bool True"), (1 + 2j, "complex"),
                      (np.array("3"), "ndarray")):
        with pytest.raises(InputError, match=f"real number of seconds, got {what}"):
            det.add(pts, timestamp=bad)  # type: ignore[arg-type]
    assert len(det) == 0 and det.stats.frames == 0


def test_a_nan_threshold_and_offline_only_flags_exit_2_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = _cli("run", "demo.yaml", "--online", "--threshold", "nan", "--out", str(out))
    assert res.exit_code == 2, res.output
    assert "online.threshold" in res.output and "finite number (got nan)" in res.output
    res = _cli("run", "demo.yaml", "--threshold", "0.5", "--out", str(out))
    assert res.exit_code == 2 and "--threshold applies to --online runs only" in res.output
    assert not out.exists()


def test_a_boolean_is_not_a_number_in_any_config(tmp_path: Path) -> None:
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline
    from seqlpd.training.config import load_train_config

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("descriptor: {type: m2dp}\nmatcher: {type: seqslam, params: {ds: true}}\n"
                   "search: {mode: exhaustive}\n")
    with pytest.raises(ConfigError, match=rf"{cfg}: matcher\.params\.ds: .*not the boolean "
                                          r"True.*seqslam"):
        Pipeline.from_config(cfg)
    base = {"descriptor": {"type": "m2dp"}, "matcher": {"type": "seqslam"},
            "search": {"mode": "exhaustive"}}
    with pytest.raises(ConfigError, match=r"search\.top_k: .*not the boolean True"):
        load_config({**base, "search": {"mode": "exhaustive", "top_k": True}})
    with pytest.raises(ConfigError, match=r"evaluation\.radius: .*not the boolean False"):
        load_config({**base, "evaluation": {"radius": False}})
    with pytest.raises(ConfigError, match=r"online\.threshold: .*finite"):
        load_config({**base, "online": {"threshold": float("nan")}})
    train = tmp_path / "train.yaml"
    train.write_text("architecture: lpd_light\ndata: {runs: true}\n")
    with pytest.raises(ConfigError, match=r"runs.*not the boolean True"):
        load_train_config(train)


def test_junk_scans_and_poses_name_the_file_and_line(tmp_path: Path) -> None:
    from seqlpd.data.formats import read_points
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.data.poses import read_kitti_poses

    vel = tmp_path / "seq" / "velodyne"
    vel.mkdir(parents=True)
    np.zeros((10, 4), np.float32).tofile(vel / "000000.bin")
    (vel / "000001.bin").write_bytes(b"\0" * 70)
    with pytest.raises(DataError, match=r"000001\.bin: truncated scan: 70 bytes"):
        KittiOdometry(path=str(tmp_path / "seq"))
    with pytest.raises(DataError, match=r"000001\.bin: truncated") as err:
        read_points(vel / "000001.bin")
    assert str(err.value).count("000001.bin") == 1 and "malformed" not in str(err.value)
    pcd = tmp_path / "neg.pcd"
    pcd.write_bytes(b"VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                    b"WIDTH 2\nHEIGHT 1\nPOINTS -5\nDATA ascii\n1 2 3\n4 5 6\n")
    with pytest.raises(DataError, match=r"neg\.pcd: PCD header declares POINTS -5"):
        read_points(pcd)
    poses = tmp_path / "poses.txt"
    eye = "1 0 0 0 0 1 0 0 0 0 1 0"
    poses.write_text(f"{eye} 0 0 0 1\n{eye} 0 0 0 2\n")
    with pytest.raises(DataError, match=r"poses\.txt: line 2 is a 4x4 pose whose bottom row "
                                        r"is 0 0 0 2, not 0 0 0 1"):
        read_kitti_poses(poses)
    poses.write_text(f"{eye}\n{eye} 0 0 0 1\n")
    assert read_kitti_poses(poses).shape == (2, 4, 4)


def _kitti(root: Path, n: int, nan_frame: int) -> Path:
    seq = root / "seq"
    (seq / "velodyne").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for i in range(n):
        pts = rng.normal(size=(300, 4)).astype(np.float32) * 10
        if i == nan_frame:
            pts[:] = np.nan
        pts.tofile(seq / "velodyne" / f"{i:06d}.bin")
    (seq / "calib.txt").write_text("Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n")
    return seq


def test_an_all_nan_scan_stops_an_offline_run_naming_frame_and_file(tmp_path: Path) -> None:
    seq = _kitti(tmp_path, 8, nan_frame=3)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump({
        "name": "nan_scan", "dataset": {"type": "kitti", "params": {"path": str(seq)}},
        "descriptor": {"type": "m2dp", "params": {"p": 2, "q": 4, "t": 8, "l": 4}},
        "matcher": {"type": "single_frame"}, "search": {"mode": "exhaustive"},
        "runtime": {"progress": False, "plots": False}}))
    out = tmp_path / "results"
    res = _cli("run", str(cfg), "--out", str(out))
    assert res.exit_code == 2, res.output
    assert _lines(res.output) == [_lines(res.output)[0]]
    assert "frame 3: " in res.output and "000003.bin: empty scan (all 300 points were NaN" \
        in res.output
    assert not out.exists()


def test_describe_out_at_a_folder_fails_before_the_work(tmp_path: Path) -> None:
    folder = tmp_path / "descs"
    folder.mkdir()
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\0" * 7)  # unreadable: the --out check must come first
    res = _cli("describe", str(junk), "--descriptor", "m2dp", "--out", str(folder))
    assert res.exit_code == 2 and "a folder, not a file" in res.output, res.output
    res = _cli("describe", str(junk), "--descriptor", "m2dp", "--out",
               str(tmp_path / "nowhere" / "d.npy"))
    assert res.exit_code == 2 and "nowhere does not exist" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["descs", "junk.bin"]
    assert not any(folder.iterdir())


def test_a_failed_online_run_leaves_no_empty_folders(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import seqlpd.online.stream as stream_mod

    def feed(det: Any, dataset: Any, progress: bool = False) -> Any:
        raise DataError("scan 2 is unreadable")

    monkeypatch.setattr(stream_mod, "feed_dataset", feed)
    drive = tmp_path / "drive"
    drive.mkdir()
    np.save(drive / "000000.npy", np.random.default_rng(0).normal(size=(300, 3)))
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump({
        "name": "fails", "descriptor": {"type": "m2dp"}, "matcher": {"type": "single_frame"},
        "search": {"mode": "exhaustive"}, "runtime": {"progress": False, "plots": False}}))
    out = tmp_path / "a" / "b"
    res = _cli("run", str(cfg), "--online", "--data", str(drive), "--out", str(out))
    assert res.exit_code == 2 and "scan 2 is unreadable" in res.output, res.output
    assert not (tmp_path / "a").exists()


def test_every_seqlpd_error_is_one_line_and_exit_2_and_debug_shows_the_traceback(
        tmp_path: Path) -> None:
    from seqlpd.cli.common import SeqlpdGroup

    demo = typer.Typer(cls=SeqlpdGroup)

    @demo.command()
    def boom() -> None:
        try:
            int("x")
        except ValueError as exc:
            raise DataError("first line\nsecond line") from exc

    @demo.command()
    def fine() -> None:
        pass

    res = CliRunner().invoke(demo, ["boom"])
    assert res.exit_code == 2
    assert _lines(res.output) == ["error: first line second line (caused by ValueError: "
                                  "invalid literal for int() with base 10: 'x')"]
    missing = str(tmp_path / "none.txt")
    res = _cli("gt", missing, "--out", str(tmp_path / "gt.csv"))
    assert res.exit_code == 2 and len(_lines(res.output)) == 1 and "Traceback" not in res.output
    for args, env in ((("--debug",), None), ((), {"SEQLPD_DEBUG": "1"})):
        res = _cli(*args, "gt", missing, "--out", str(tmp_path / "gt.csv"), env=env)
        assert res.exit_code == 2 and "Traceback (most recent call last)" in res.output
        assert _lines(res.output)[-1].startswith("error: ") and missing in res.output
    assert not (tmp_path / "gt.csv").exists()
