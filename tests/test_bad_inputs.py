"""Bad inputs get a named error, never a silent acceptance: non-rigid poses, alias bombs and
duplicate keys in configs, a plugin that calls sys.exit() at import, a run name that would
escape the results folder, ground truth from a NaN radius or backward timestamps."""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
import pytest

from seqlpd.config.loader import load_config
from seqlpd.errors import ConfigError, DataError, InputError
from seqlpd.export.common import check_pose, check_poses
from tests.online_helpers import detector, stream


def test_scaled_or_sheared_poses_are_refused() -> None:
    scaled = np.eye(4)
    scaled[:3, :3] *= 2.0
    sheared = np.eye(4)
    sheared[0, 1] = 0.3
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    bad_row = np.eye(4)
    bad_row[3, 3] = 2.0
    for pose in (scaled, sheared, mirror, bad_row):
        with pytest.raises(InputError, match="not rigid"):
            check_pose(pose, what="pose")
    with pytest.raises(InputError, match="pose 1 is not rigid"):
        check_poses(np.stack([np.eye(4), scaled]), what="poses")
    det = detector()
    with pytest.raises(InputError, match="not rigid"):
        det.add_descriptor(stream(n_lap=10)[1][0], pose=scaled)
    assert len(det) == 0


def test_yaml_alias_bombs_and_duplicate_keys_are_config_errors(tmp_path: Path) -> None:
    bomb = ["a: &a [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 12):
        bomb.append(f"{chr(97 + i)}: &{chr(97 + i)} [{', '.join([f'*{chr(96 + i)}'] * 9)}]")
    f = tmp_path / "bomb.yaml"
    f.write_text("\n".join(bomb) + "\ndescriptor: {type: m2dp}\nmatcher: {type: seqslam}\n")
    with pytest.raises(ConfigError, match="aliases"):
        load_config(f)
    dup = tmp_path / "dup.yaml"
    dup.write_text("descriptor: {type: m2dp}\nmatcher: {type: seqslam}\nmatcher: "
                   "{type: single_frame}\nsearch: {mode: exhaustive}\n")
    with pytest.raises(ConfigError, match="duplicate key 'matcher'"):
        load_config(dup)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(latin)


def test_a_run_name_of_dots_is_refused() -> None:
    for name in ("..", "."):
        with pytest.raises(ConfigError, match="name"):
            load_config({"name": name, "descriptor": {"type": "m2dp"},
                         "matcher": {"type": "single_frame"}, "search": {"mode": "exhaustive"}})


def test_a_plugin_that_exits_at_import_is_listed_broken(monkeypatch: pytest.MonkeyPatch) -> None:
    from seqlpd.plugins import manager

    class ExitingEntryPoint:
        name, group, value = "exiter", "seqlpd", "exiter"
        dist = types.SimpleNamespace(name="seqlpd-exiter", version="0.1")

        def load(self) -> object:
            raise SystemExit(3)

    monkeypatch.setattr(manager, "_entry_points", lambda: [ExitingEntryPoint()])
    _, infos, broken = manager.load_plugins()
    assert "exiter" not in infos
    assert any(b.name == "exiter" and "SystemExit" in b.error for b in broken)


def test_ground_truth_refuses_nan_radius_and_backward_times(tmp_path: Path) -> None:
    from seqlpd.data.groundtruth import loop_ground_truth
    from seqlpd.data.poses import read_times

    xy = np.c_[np.arange(100.0), np.zeros(100)]
    with pytest.raises(InputError, match="radius"):
        loop_ground_truth(xy, radius=float("nan"))
    t = np.arange(100.0)
    t[40] = 1.0
    with pytest.raises(InputError, match="backwards at frame 40"):
        loop_ground_truth(xy, min_gap_seconds=5.0, timestamps=t)
    f = tmp_path / "times.txt"
    f.write_text("0.0\n0.1\n0.05\n")
    with pytest.raises(DataError, match=r"times\.txt.*backwards at line 3"):
        read_times(f)


def test_a_sequence_window_longer_than_the_drive_is_a_config_error() -> None:
    from seqlpd.pipeline import Pipeline
    from tests.worlds import PointWorld

    cfg = {"descriptor": {"type": "m2dp"}, "matcher": {"type": "seqslam", "params": {"ds": 50}},
           "search": {"mode": "exhaustive"}, "runtime": {"progress": False, "plots": False}}
    with pytest.raises(ConfigError, match=r"matcher\.params\.ds.*50 frames.*longer than the "
                                          r"dataset \(30 frames\)"):
        Pipeline.from_config(cfg).run(PointWorld(n_lap=10))


def test_odd_timestamps_and_points_are_named_errors() -> None:
    det = detector()
    pts = np.random.default_rng(0).normal(size=(200, 3)).astype(np.float32)
    with pytest.raises(InputError, match="number of seconds"):
        det.add(pts, timestamp="abc")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="one number"):
        det.add(pts, timestamp=np.array([1.0, 2.0]))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="dtype object"):
        det.add(pts.astype(object))
    with pytest.raises(InputError, match="dtype complex"):
        det.add(pts.astype(np.complex64))
    assert len(det) == 0 and det.stats.frames == 0


def test_an_empty_training_config_starts_nothing(tmp_path: Path) -> None:
    from seqlpd.training.config import load_train_config

    empty = tmp_path / "train.yaml"
    empty.write_text("# nothing yet\n")
    with pytest.raises(ConfigError, match="training config is empty"):
        load_train_config(empty)
    assert not (tmp_path / "runs").exists()


def test_out_pointing_at_a_file_fails_before_the_work(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from seqlpd.cli.main import app

    target = tmp_path / "results.txt"
    target.write_text("keep me")
    res = CliRunner().invoke(app, ["run", "demo.yaml", "--out", str(target)])
    assert res.exit_code == 2 and "a file, not a folder" in res.output
    assert target.read_text() == "keep me"
