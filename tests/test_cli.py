"""The core commands: --version, run, describe, demo; bad input exits non-zero, writes nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from seqlpd.cli.main import app

DATA = Path(__file__).parent / "data"
runner = CliRunner()


def test_version_reports_backends() -> None:
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0
    assert "seqlpd 0." in res.output and "torch:" in res.output and "ray:" in res.output


def test_run_missing_config(tmp_path: Path) -> None:
    res = runner.invoke(app, ["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "not found" in res.output


def test_run_misspelt_component_writes_nothing(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"descriptor": {"type": "m2dpp"},
                                   "matcher": {"type": "single_frame"},
                                   "search": {"mode": "exhaustive"}}))
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 2
    assert "did you mean 'm2dp'" in res.output and "available:" in res.output
    assert not out.exists()


def test_describe_writes_a_batch(tmp_path: Path) -> None:
    scan = DATA / "kitti00_000000_4096.bin"
    out = tmp_path / "d.npy"
    res = runner.invoke(app, ["describe", str(scan), str(scan), "--descriptor", "m2dp",
                              "--set", "sign_rule=skew", "--out", str(out)])
    assert res.exit_code == 0, res.output
    d = np.load(out)
    assert d.shape == (2, 192) and d.dtype == np.float32
    assert np.array_equal(d[0], d[1])


@pytest.mark.parametrize("setting, fragment", [("p=-1", "params.p"), ("pp=3", "did you mean"),
                                               ("p", "key=value")])
def test_describe_rejects_bad_parameters(tmp_path: Path, setting: str, fragment: str) -> None:
    out = tmp_path / "d.npy"
    res = runner.invoke(app, ["describe", str(DATA / "kitti00_000000_4096.bin"),
                              "--descriptor", "m2dp", "--set", setting, "--out", str(out)])
    assert res.exit_code == 2 and fragment in res.output
    assert not out.exists()


def test_describe_names_a_truncated_file(tmp_path: Path) -> None:
    bad = tmp_path / "cut.bin"
    bad.write_bytes((DATA / "kitti00_000000_4096.bin").read_bytes()[:1001])
    res = runner.invoke(app, ["describe", str(bad), "--descriptor", "m2dp", "--out",
                              str(tmp_path / "d.npy")])
    assert res.exit_code == 2 and "cut.bin" in res.output


@pytest.mark.slow
def test_demo_end_to_end(tmp_path: Path) -> None:
    res = runner.invoke(app, ["demo", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    seq = json.loads((tmp_path / "demo_seqlpd_scancontext" / "latest" / "metrics.json").read_text())
    single = json.loads((tmp_path / "demo_single_frame_scancontext" / "latest" /
                         "metrics.json").read_text())
    assert seq["n_true_loops"] > 100 and seq["n_reverse_loop_queries"] > 50
    # With Scan Context's lateral variants both pipelines reach about 0.99 here, the single
    # frame slightly ahead (docs/matching.md), so each is held to a floor, reverse revisits too.
    assert seq["max_f1"] > 0.98 and single["max_f1"] > 0.98, (seq["max_f1"], single["max_f1"])
    for m in (seq, single):
        assert m["by_direction"]["reverse"]["max_f1"] > 0.95, m["by_direction"]
    curve = tmp_path / "demo_seqlpd_scancontext" / "latest" / "pr_curve.png"
    assert curve.stat().st_size > 10_000
