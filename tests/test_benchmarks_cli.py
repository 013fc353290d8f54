"""Every benchmark script parses its arguments and prepares its outputs before any work (#17).

``benchmarks/results`` is ignored by git, so a fresh clone lacks it: each script must create the
folders it writes to, and find out that it cannot write there, before the benchmark runs.
``--setup-only`` stops a script right after that, so these tests do no benchmark work.
"""

from __future__ import annotations

import importlib
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
# every script; files starting with "_" are helpers (_common.py), not benchmarks
SCRIPTS = sorted(p for p in BENCH.glob("*.py") if not p.name.startswith("_"))
RESULTS = "benchmarks/results"  # where _common.RESULTS points during a test, under tmp_path

# Per script: arguments it needs besides --setup-only ("{tmp}" is the test's tmp_path), and the
# folders under tmp_path that --setup-only must have created. Outputs that by default lie
# outside benchmarks/results are sent to tmp_path, so the test never writes into the checkout.
# A script missing here must run with no arguments and write nothing (results included).
CASES: dict[str, tuple[list[str], list[str]]] = {
    "bench_mapclosures": ([], [RESULTS]),
    "bench_online": ([], [RESULTS]),
    "real_kitti": ([], [RESULTS]),
    "real_retrieval": ([], [RESULTS]),
    "verification_gate": ([], [RESULTS]),
    "bench_online_growth": ([], [RESULTS]),
    "sequence_spacing": ([], [RESULTS]),
    "m2dp_signs": ([], [RESULTS]),
    "bench_pose_graph": ([], [RESULTS]),
    "bench_slam": ([], [RESULTS]),
    "bench_heap": ([], [RESULTS]),
    "level_prior": ([], [RESULTS]),
    "graph_noise": ([], [RESULTS]),
    "bench_kiss_slam": (["--kiss-python", sys.executable], [RESULTS]),
    "bench_scale": (["--plot", "{tmp}/plot/scale_latency.png"], [RESULTS, "plot"]),
    "bench_verification": (["--drive", "demo:1"], [RESULTS]),
    "verifier_criteria": (["--drive", "demo:1"], [RESULTS]),
    "fig_sim_vs_real": (["--out", "{tmp}/x/fig.png"], ["x"]),
    "table1": (["--json", "{tmp}/x/table1.json"], ["x"]),
    "input_stats": (["--json", "{tmp}/x/stats.json"], ["x"]),
}


@pytest.fixture
def common(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    """``benchmarks/_common`` as the scripts import it; sys.path is restored afterwards."""
    monkeypatch.setattr(sys, "path", [str(BENCH), *sys.path])
    module = importlib.import_module("_common")
    assert Path(module.__file__ or "") == BENCH / "_common.py"
    return module


def load(path: Path, monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    """Import a script under a name of its own (its ``__main__`` block does not run)."""
    name = f"_bench_cli_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)
    return module


def test_scripts_found() -> None:
    names = {p.stem for p in SCRIPTS}
    assert {"bench_online", "bench_verification", "table1"} <= names
    assert set(CASES) <= names, f"CASES names scripts that are gone: {set(CASES) - names}"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_setup_only_prepares_outputs(script: Path, tmp_path: Path, common: ModuleType,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    results = tmp_path / "benchmarks" / "results"
    monkeypatch.setattr(common, "RESULTS", results)
    prepared: list[Path] = []
    real_prepare = common.prepare_output

    def recording(path: Path | None) -> Any:
        if path is not None:
            prepared.append(Path(path))
        return real_prepare(path)

    monkeypatch.setattr(common, "prepare_output", recording)
    module = load(script, monkeypatch)
    extra, folders = CASES.get(script.stem, ([], []))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in extra] + ["--setup-only"]

    assert module.main(argv) in (None, 0)

    for folder in folders:
        assert (tmp_path / folder).is_dir(), f"{script.name} did not create {folder}"
    if RESULTS in folders:
        assert any(p.parent == results for p in prepared), prepared
    else:
        assert not results.exists(), f"{script.name} created {results} but writes nothing there"
    assert all(p.is_relative_to(tmp_path) for p in prepared), f"outside tmp_path: {prepared}"
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written == [], f"--setup-only left files behind: {written}"


def test_prepare_output_creates_folders_and_leaves_no_probe(tmp_path: Path,
                                                            common: ModuleType) -> None:
    target = tmp_path / "a" / "b" / "out.json"
    assert common.prepare_output(target) == target
    assert target.parent.is_dir() and list(target.parent.iterdir()) == []
    target.write_text("kept")
    assert common.prepare_output(target) == target
    assert target.read_text() == "kept"
    assert list(target.parent.iterdir()) == [target]
    assert common.prepare_output(None) is None


def test_prepare_output_unwritable_exits_naming_the_path(tmp_path: Path,
                                                         common: ModuleType) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    target = blocker / "results" / "online.json"  # its folder would have to be inside a file
    with pytest.raises(SystemExit) as info:
        common.prepare_output(target)
    assert str(target) in str(info.value.code)
    assert isinstance(info.value.__cause__, OSError)


def test_prepare_output_refuses_a_folder(tmp_path: Path, common: ModuleType) -> None:
    with pytest.raises(SystemExit, match="cannot write the output"):
        common.prepare_output(tmp_path)


def test_direct_invocation_from_another_folder(tmp_path: Path) -> None:
    """``python benchmarks/x.py`` finds _common whatever the working folder."""
    res = subprocess.run([sys.executable, str(BENCH / "bench_sim.py"), "--setup-only"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout == ""
