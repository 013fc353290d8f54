"""Running sweeps: stage reuse, failed runs, resume, kill-then-resume, the report, Ray."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from seqlpd.ablation.engines import LocalEngine
from seqlpd.ablation.report import write_report
from seqlpd.ablation.runner import SweepOutcome, run_sweep
from seqlpd.ablation.sweep import Sweep, load_sweep
from tests.ablation_helpers import make_drive, small_sweep

CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture(scope="module")
def drive(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_drive(tmp_path_factory.mktemp("drive") / "scans")


@pytest.fixture(scope="module")
def swept(drive: Path, tmp_path_factory: pytest.TempPathFactory
          ) -> tuple[Sweep, SweepOutcome, Path]:
    out = tmp_path_factory.mktemp("sweep")
    sweep = load_sweep(small_sweep(drive))
    return sweep, run_sweep(sweep, out, LocalEngine(1)), out


def _metrics(outcome: SweepOutcome) -> dict[str, dict[str, Any]]:
    keys = ("max_f1", "recall_at_100_precision", "average_precision", "recall_at_1",
            "recall_at_1pct", "n_queries", "n_true_loops")
    return {r["name"]: {k: r["metrics"][k] for k in keys} for r in outcome.records}


def test_descriptors_extracted_once_per_dataset_descriptor_pair(swept: Any) -> None:
    _, outcome, _ = swept
    c = outcome.counters
    assert c["runs"] == 4 and c["runs_executed"] == 4
    assert c["descriptor_pairs"] == 2 and c["descriptor_extractions"] == 2
    assert c["clustering_pairs"] == 2 and c["clusterings"] == 2
    assert all(r["status"] == "ok" for r in outcome.records)
    m = outcome.records[0]["metrics"]
    assert m["n_true_loops"] > 0 and 0.0 <= m["max_f1"] <= 1.0
    # runs that share descriptors share their extraction time, measured once
    t = {r["name"]: r["times"]["describe_ms_per_frame"] for r in outcome.records}
    assert t["drive__m2dp__single"] == t["drive__m2dp__seqslam"]


def test_cached_stages_give_the_same_metrics_as_a_plain_pipeline_run(swept: Any) -> None:
    from seqlpd.pipeline import Pipeline

    sweep, outcome, _ = swept
    spec = sweep.runs[1]
    plain = Pipeline.from_config(spec.config).run()
    got = outcome.records[1]["metrics"]
    for k in ("max_f1", "average_precision", "recall_at_100_precision", "n_true_loops"):
        assert got[k] == plain.metrics[k], k


def test_resume_skips_finished_runs_and_reuses_cache(swept: Any) -> None:
    sweep, first, out = swept
    again = run_sweep(sweep, out, LocalEngine(1), resume=True)
    assert again.counters["runs_skipped"] == 4 and again.executed == []
    assert again.counters["descriptor_extractions"] == 0
    assert _metrics(again) == _metrics(first)
    fresh = run_sweep(sweep, out, LocalEngine(1))  # no --resume: rerun, stages from cache
    assert fresh.counters["runs_executed"] == 4 and fresh.counters["descriptor_extractions"] == 0
    assert _metrics(fresh) == _metrics(first)


def test_failed_run_is_recorded_and_others_go_on(drive: Path, tmp_path: Path) -> None:
    data = small_sweep(drive)
    data["datasets"].append({"label": "gone", "type": "folder",
                             "params": {"path": str(tmp_path / "missing")}})
    data["axes"]["matcher"] = data["axes"]["matcher"][:1]
    sweep = load_sweep(data)
    outcome = run_sweep(sweep, tmp_path / "out", LocalEngine(1))
    status = {r["name"]: r["status"] for r in outcome.records}
    assert status == {"drive__m2dp__single": "ok", "drive__m2dp_small__single": "ok",
                      "gone__m2dp__single": "failed", "gone__m2dp_small__single": "failed"}
    failed = next(r for r in outcome.records if r["name"] == "gone__m2dp__single")
    assert "missing" in failed["error"] and "not a folder" in failed["error"]
    write_report(sweep, outcome, tmp_path / "out", "local")
    md = (tmp_path / "out" / "table.md").read_text()
    assert re.search(r"gone__m2dp__single .*failed: dataset failed to open", md)
    assert md.index("drive__") < md.index("gone__")


def test_report_files(swept: Any) -> None:
    sweep, outcome, out = swept
    paths = write_report(sweep, outcome, out, "local")
    results = json.loads(paths["json"].read_text())
    assert results["counters"]["descriptor_extractions"] == 2
    assert len(results["runs"]) == 4 and results["axes"] == ["descriptor", "matcher"]
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert header[:4] == ["run", "dataset", "descriptor", "matcher"]
    assert {"max F1", "R@100%P", "AP", "Recall@1", "Recall@1%", "match ms/query"} <= set(header)
    page = paths["html"].read_text()
    assert page.count("data:image/png;base64,") == 4  # PR, difference, t-SNE, trajectory
    assert "src='http" not in page and "<link" not in page


def test_report_renders_in_headless_chromium(swept: Any, tmp_path: Path) -> None:
    if not CHROMIUM.is_file():
        pytest.skip(f"{CHROMIUM} is absent: apt-get install -y chromium to run this test")
    sweep, outcome, out = swept
    page = write_report(sweep, outcome, out, "local")["html"]
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--virtual-time-budget=5000", "--dump-dom", page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout
    total = re.search(r'data-images-total="(\d+)"', dom)
    loaded = re.search(r'data-images-loaded="(\d+)"', dom)
    assert total and loaded, dom[:500]
    assert int(total.group(1)) == 4 and int(loaded.group(1)) == 4
    shot = tmp_path / "shot.png"
    subprocess.run([*cmd[:-2], f"--screenshot={shot}", "--window-size=1200,2400",
                    page.as_uri()], capture_output=True, timeout=120, check=True)
    assert shot.stat().st_size > 20_000


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "from seqlpd.cli.main import main; main()", *args]


def test_kill_then_resume_does_not_redo_finished_runs(drive: Path, tmp_path: Path) -> None:
    data = small_sweep(drive)
    data["axes"] = {"matcher.params.ds": [2, 3, 4, 5, 6, 7, 8, 9, 10, 11]}
    f = tmp_path / "sweep.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    proc = subprocess.Popen(_cli("ablate", str(f), "--workers", "1", "--out", str(out)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "runs").glob("*/record.json")):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.parent.name: p.read_bytes() for p in (out / "runs").glob("*/record.json")}
    assert 1 <= len(before) < 10, "the sweep must be killed halfway"
    res = subprocess.run(_cli("ablate", str(f), "--workers", "1", "--out", str(out),
                              "--resume"), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    results = json.loads((out / "results.json").read_text())
    c = results["counters"]
    assert c["runs_skipped"] == len(before) and c["runs_executed"] == 10 - len(before)
    assert c["descriptor_extractions"] == 0  # extracted before the kill, read from the cache
    for name, raw in before.items():  # finished records are untouched
        assert (out / "runs" / name / "record.json").read_bytes() == raw
    assert all(r["status"] == "ok" for r in results["runs"])
    assert sum(r["resumed"] for r in results["runs"]) == len(before)


def test_cli_dry_run_and_errors(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from seqlpd.cli.main import app

    data = small_sweep(tmp_path)
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    res = CliRunner().invoke(app, ["ablate", str(f), "--dry-run"])
    assert res.exit_code == 0 and "tiny: 4 runs (0 excluded)" in res.output
    assert "drive__m2dp_small__seqslam" in res.output
    data["axes"]["matcher.params.vmn"] = [0.5]
    f.write_text(yaml.safe_dump(data))
    res = CliRunner().invoke(app, ["ablate", str(f), "--dry-run"])
    assert res.exit_code == 2 and "nearest valid path: 'matcher.params.vmin'" in res.output
    res = CliRunner().invoke(app, ["ablate", str(f), "--engine", "spark"])
    assert res.exit_code == 2


@pytest.mark.slow
def test_ray_engine_gives_identical_metrics(drive: Path, tmp_path: Path, swept: Any) -> None:
    ray = pytest.importorskip("ray", reason="ray is not installed: pip install 'seqlpd[ray]'")
    from seqlpd.ablation.engines import RayEngine

    sweep, local, _ = swept
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        # data_min_frames below the drive's length: extraction goes through Ray Data actors
        outcome = run_sweep(sweep, tmp_path / "ray", RayEngine(data_min_frames=10))
    finally:
        ray.shutdown()
    assert outcome.counters["descriptor_extractions"] == 2
    assert _metrics(outcome) == _metrics(local)
    shutil.rmtree(tmp_path / "ray", ignore_errors=True)
