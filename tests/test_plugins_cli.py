"""``seqlpd plugins [--json]`` and ``seqlpd check-plugin``."""

from __future__ import annotations

import importlib.util
import json
from typing import Any

import pytest
from typer.testing import CliRunner

from seqlpd.cli.main import app
from seqlpd.plugins import manager
from seqlpd.plugins.registry import get_registry
from tests._plugin_fakes import FakeDist, FakeEntryPoint, Histogram, WrongShape, plugin_module

runner = CliRunner()
HAS_HR = importlib.util.find_spec("seqlpd_heightrings") is not None


@pytest.fixture
def fake_eps(monkeypatch: pytest.MonkeyPatch) -> Any:
    """Installed entry points replaced by fakes; the real registry comes back afterwards."""
    eps: list[FakeEntryPoint] = []
    monkeypatch.setattr(manager, "_entry_points", lambda: list(eps))
    yield eps
    monkeypatch.undo()
    get_registry(reload=True)


def test_plugins_json_lists_components_with_origin_and_params(fake_eps: list) -> None:
    fake_eps += [FakeEntryPoint("fakes", plugin_module("fakes", Histogram),
                                FakeDist("pkg-f", "3.1")),
                 FakeEntryPoint("broken", ImportError("needs libfoo"), FakeDist("pkg-b", "0.1"))]
    get_registry(reload=True)
    res = runner.invoke(app, ["plugins", "--json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.output)
    comp = {(c["kind"], c["name"]): c for c in report["components"]}
    fake = comp[("descriptor", "fake_hist")]
    assert (fake["distribution"], fake["version"], fake["plugin"]) == ("pkg-f", "3.1", "fakes")
    assert fake["params"] == {"bins": 8} and fake["parameters"][0]["default"] == 8
    assert {"plugin": "broken", "distribution": "pkg-b", "version": "0.1",
            "error": "ImportError: needs libfoo"} in report["broken"]
    for c in report["components"]:  # every component states where it comes from
        assert c["distribution"] and c["version"] and c["kind"] in get_registry().kinds()


def test_plugins_table_shows_broken_plugins(fake_eps: list) -> None:
    fake_eps.append(FakeEntryPoint("broken", ImportError("needs libfoo"), FakeDist("pkg-b")))
    get_registry(reload=True)
    res = runner.invoke(app, ["plugins"], env={"COLUMNS": "200"})
    assert res.exit_code == 0 and "broken plugins" in res.output and "needs libfoo" in res.output


@pytest.mark.skipif(not HAS_HR, reason="seqlpd-heightrings is not installed "
                                       "(pip install ./plugins/seqlpd-heightrings)")
def test_installed_example_plugin_is_listed_and_vanishes_without_its_entry_point(
        fake_eps: list) -> None:
    from importlib import metadata

    fake_eps += [ep for ep in metadata.entry_points(group="seqlpd")]
    get_registry(reload=True)
    listed = json.loads(runner.invoke(app, ["plugins", "--json"]).output)["components"]
    hr = [c for c in listed if c["name"] == "height_rings"]
    assert {c["kind"] for c in hr} == {"descriptor"}
    assert {c["distribution"] for c in hr} == {"seqlpd-heightrings"}
    fake_eps.clear()  # what `pip uninstall seqlpd-heightrings` does to the entry points
    get_registry(reload=True)
    listed = json.loads(runner.invoke(app, ["plugins", "--json"]).output)["components"]
    assert not [c for c in listed if c["name"] == "height_rings"]


def test_check_plugin_passes_for_scancontext() -> None:
    get_registry(reload=True)
    res = runner.invoke(app, ["check-plugin", "scancontext", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert {r["kind"] for r in rows} == {"descriptor", "matcher"}
    assert all(r["status"] != "fail" for r in rows)


def test_check_plugin_fails_with_a_readable_reason(fake_eps: list) -> None:
    fake_eps.append(FakeEntryPoint("bad", plugin_module("bad", WrongShape), FakeDist("pkg-bad")))
    get_registry(reload=True)
    res = runner.invoke(app, ["check-plugin", "pkg-bad"], env={"COLUMNS": "250"})
    assert res.exit_code == 1
    assert "fail" in res.output and "expected (3, 8)" in res.output


def test_check_plugin_unknown_name_suggests(fake_eps: list) -> None:
    fake_eps.append(FakeEntryPoint("f", plugin_module("f", Histogram), FakeDist("pkg-f")))
    get_registry(reload=True)
    res = runner.invoke(app, ["check-plugin", "fake_hsit"])
    assert res.exit_code == 2
    assert "did you mean 'fake_hist'" in res.output
    res = runner.invoke(app, ["check-plugin", "fake_hist", "--kind", "matcher"])
    assert res.exit_code == 2


def test_listing_survives_a_component_whose_info_needs_a_missing_backend(
        fake_eps: list) -> None:
    class NeedsTorch(Histogram):
        """Its info() imports an optional backend that is not installed."""

        name = "needs_backend"

        @classmethod
        def info(cls) -> dict[str, Any]:
            raise ModuleNotFoundError("No module named 'torch'")

    fake_eps.append(FakeEntryPoint("nt", plugin_module("nt", NeedsTorch), FakeDist("pkg-nt")))
    get_registry(reload=True)
    res = runner.invoke(app, ["plugins", "--json", "--details"])
    assert res.exit_code == 0, res.output
    comp = {c["name"]: c for c in json.loads(res.output)["components"]}
    assert "torch" in comp["needs_backend"]["info"]["info_error"]


def test_listing_plugins_does_not_import_torch() -> None:
    """seqlpd plugins stays fast: torch (3 s to import) is loaded only for --details."""
    import subprocess
    import sys

    code = ("import sys; from typer.testing import CliRunner; from seqlpd.cli.main import app; "
            "r = CliRunner().invoke(app, ['plugins', '--json']); assert r.exit_code == 0, "
            "r.output; print('torch' in sys.modules, 'sklearn' in sys.modules, "
            "'scipy.spatial' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "False", "False"], out.stdout + out.stderr
