"""``seqlpd run`` passes on only the flags a user gave: a config's value survives when its
flag is absent, and a given flag wins."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import seqlpd.online.stream as stream_mod
from seqlpd.cli.main import app
from tests.online_helpers import M2DP_64, MATCHER


class _Stop(Exception):
    """Raised by the patched feed, once the detector and dataset are built."""


@pytest.fixture()
def captured(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    seen: dict[str, Any] = {}

    def feed(det: Any, dataset: Any, progress: bool = False) -> Any:
        seen.update(det=det, dataset=dataset)
        raise _Stop

    monkeypatch.setattr(stream_mod, "feed_dataset", feed)
    return seen


def _config(tmp_path: Path) -> Path:
    drive = tmp_path / "drive"
    drive.mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        np.save(drive / f"{i:06d}.npy", rng.normal(size=(500, 3)).astype(np.float32))
    other = tmp_path / "other"
    other.mkdir()
    for i in range(5):
        np.save(other / f"{i:06d}.npy", rng.normal(size=(500, 3)).astype(np.float32))
    cfg = {"name": "flags", "dataset": {"type": "folder", "params": {"path": str(drive)}},
           "descriptor": {"type": "m2dp", "params": M2DP_64},
           "matcher": {"type": "seqslam", "params": MATCHER},
           "verifier": {"type": "gicp", "params": {"headings": 6}},
           "search": {"mode": "exhaustive"},
           "online": {"threshold": -0.25, "recluster": "background", "exclude_recent": 7},
           "runtime": {"progress": False, "plots": False}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _run(cfg: Path, tmp_path: Path, *flags: str) -> None:
    res = CliRunner().invoke(app, ["run", str(cfg), "--online", "--out", str(tmp_path / "out"),
                                   *flags])
    assert isinstance(res.exception, _Stop), res.output


def test_config_values_survive_absent_flags(tmp_path: Path, captured: dict[str, Any]) -> None:
    """Was: --online always passed threshold=None and recluster='sync' over the config's."""
    _run(_config(tmp_path), tmp_path)
    det = captured["det"]
    assert det.params.threshold == -0.25          # --threshold absent
    assert det.params.recluster == "background"    # no flag sets it
    assert det.recent.frames == 7
    assert det.verifier is not None and det.verifier.name == "gicp"   # --verifier absent
    assert det.verifier.params.headings == 6
    assert len(captured["dataset"]) == 3           # --data absent: the config's dataset


def test_threshold_flag_wins(tmp_path: Path, captured: dict[str, Any]) -> None:
    _run(_config(tmp_path), tmp_path, "--threshold", "-0.5")
    assert captured["det"].params.threshold == -0.5
    assert captured["det"].params.recluster == "background"


def test_verifier_flag_wins(tmp_path: Path, captured: dict[str, Any]) -> None:
    _run(_config(tmp_path), tmp_path, "--verifier", "none")
    assert captured["det"].verifier is None
    assert captured["det"].params.threshold == -0.25


def test_data_flag_wins(tmp_path: Path, captured: dict[str, Any]) -> None:
    _run(_config(tmp_path), tmp_path, "--data", str(tmp_path / "other"))
    assert len(captured["dataset"]) == 5
    assert captured["det"].params.threshold == -0.25


def test_unset_recluster_keeps_the_default(tmp_path: Path, captured: dict[str, Any]) -> None:
    cfg = _config(tmp_path)
    data = yaml.safe_load(cfg.read_text())
    del data["online"]["recluster"]
    cfg.write_text(yaml.safe_dump(data))
    _run(cfg, tmp_path)
    assert captured["det"].params.recluster == "background"
