"""The registry and plugin manager: duplicates, broken plugins, schemas, disabling, tracing."""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import pytest
from pydantic import BaseModel, Field

from seqlpd.errors import ConfigError, RegistryError
from seqlpd.plugins import manager
from seqlpd.plugins.hookspecs import Register, hookimpl
from seqlpd.plugins.manager import PluginInfo, load_plugins, new_manager
from seqlpd.plugins.registry import (
    DuplicateComponentError,
    check_component,
    get_registry,
    registry_from_manager,
)
from tests._plugin_fakes import FakeDist, FakeEntryPoint, Histogram, TinyParams, plugin_module


@pytest.fixture
def entry_points(monkeypatch: pytest.MonkeyPatch) -> Any:
    """Replace the installed entry points; the real registry is rebuilt afterwards."""
    eps: list[FakeEntryPoint] = []
    monkeypatch.setattr(manager, "_entry_points", lambda: list(eps))
    yield eps
    monkeypatch.undo()
    get_registry(reload=True)


def third_party(eps: list[FakeEntryPoint]) -> Any:
    pm, infos, broken = load_plugins(default_plugins=())
    return registry_from_manager(pm, infos, broken)


class Other(Histogram):
    """Second fake descriptor."""

    name: ClassVar[str] = "fake_other"


def test_duplicate_name_is_an_error_naming_both_distributions() -> None:
    pm = new_manager()
    pm.register(plugin_module("a", Histogram), name="plugin_a")
    pm.register(plugin_module("b", Histogram), name="plugin_b")
    infos = {"plugin_a": PluginInfo("plugin_a", "dist-alpha", "1.0"),
             "plugin_b": PluginInfo("plugin_b", "dist-beta", "2.0")}
    with pytest.raises(DuplicateComponentError) as err:
        registry_from_manager(pm, infos)
    msg = str(err.value)
    assert "fake_hist" in msg and "dist-alpha" in msg and "dist-beta" in msg
    assert "SEQLPD_DISABLE_PLUGINS" in msg


def test_duplicate_through_entry_points_and_disable_resolves_it(
        entry_points: list[FakeEntryPoint], monkeypatch: pytest.MonkeyPatch) -> None:
    entry_points += [FakeEntryPoint("one", plugin_module("one", Histogram), FakeDist("pkg-one")),
                     FakeEntryPoint("two", plugin_module("two", Histogram), FakeDist("pkg-two"))]
    with pytest.raises(RegistryError, match=r"pkg-one.*pkg-two"):
        third_party(entry_points)
    monkeypatch.setenv("SEQLPD_DISABLE_PLUGINS", "two")
    reg = third_party(entry_points)
    assert reg.get("descriptor", "fake_hist").distribution == "pkg-one"
    assert "two" not in reg.plugins


def test_broken_import_is_listed_and_the_rest_work(entry_points: list[FakeEntryPoint]) -> None:
    entry_points += [
        FakeEntryPoint("bad", ModuleNotFoundError("No module named 'missing_dep'"),
                       FakeDist("pkg-bad", "0.3")),
        FakeEntryPoint("good", plugin_module("good", Histogram), FakeDist("pkg-good")),
    ]
    reg = get_registry(reload=True)
    assert reg.get("descriptor", "fake_hist").distribution == "pkg-good"
    bad = [b for b in reg.broken if b.name == "bad"]
    assert len(bad) == 1 and bad[0].distribution == "pkg-bad" and bad[0].version == "0.3"
    assert "ModuleNotFoundError" in bad[0].error and "missing_dep" in bad[0].error
    with pytest.raises(RegistryError, match="missing_dep"):  # lookups say why a name is absent
        reg.get("descriptor", "fake_from_bad")


def test_hook_that_raises_and_misspelt_hook_are_broken(
        entry_points: list[FakeEntryPoint]) -> None:
    class Raising:
        @hookimpl
        def register_descriptors(self, register: Register) -> None:
            raise ImportError("torch is not installed")

    class Misspelt:
        @hookimpl
        def register_descriptor(self, register: Register) -> None:
            """Not a seqlpd hook."""

    entry_points += [FakeEntryPoint("raising", Raising(), FakeDist("pkg-r")),
                     FakeEntryPoint("misspelt", Misspelt(), FakeDist("pkg-m")),
                     FakeEntryPoint("good", plugin_module("good", Other), FakeDist("pkg-g"))]
    reg = third_party(entry_points)
    errors = {b.name: b.error for b in reg.broken}
    assert "torch is not installed" in errors["raising"]
    assert "register_descriptor" in errors["misspelt"] and "known hooks" in errors["misspelt"]
    assert reg.names("descriptor") == ["fake_other"]


def test_invalid_param_schema_is_rejected_with_the_component_name() -> None:
    class NotSeqlpdParams(BaseModel):
        x: int = 1

    class BadDefault(TinyParams):
        window: int = Field(-3, ge=0)

    class Opaque:
        """Not a pydantic type: no JSON schema, so it cannot be documented or put in YAML."""

    class Arbitrary(TinyParams, arbitrary_types_allowed=True):
        thing: Opaque = Field(default_factory=Opaque)

    def make(name: str, params: type) -> type:
        return type(name, (Histogram,), {"name": name, "Params": params})

    with pytest.raises(RegistryError, match=r"descriptor 'plain_model'.*seqlpd.Params"):
        check_component("descriptor", make("plain_model", NotSeqlpdParams))
    with pytest.raises(RegistryError, match=r"descriptor 'bad_default'.*'window'"):
        check_component("descriptor", make("bad_default", BadDefault))
    with pytest.raises(RegistryError, match=r"descriptor 'opaque'.*invalid parameter schema"):
        check_component("descriptor", make("opaque", Arbitrary))
    with pytest.raises(RegistryError, match=r"'Bad Name' must match"):
        check_component("descriptor", make("Bad Name", TinyParams))
    with pytest.raises(RegistryError, match="not a subclass"):
        check_component("matcher", Histogram)


def test_rejected_component_marks_plugin_broken_and_keeps_siblings() -> None:
    class BadDefault(TinyParams):
        bins: int = Field(0, ge=1)

    bad = type("broken_bins", (Histogram,), {"name": "broken_bins", "Params": BadDefault})
    pm = new_manager()
    pm.register(plugin_module("p", Histogram, bad), name="p")
    reg = registry_from_manager(pm, {"p": PluginInfo("p", "pkg-p", "1")})
    assert reg.names("descriptor") == ["fake_hist"]
    assert any("broken_bins" in b.error for b in reg.broken)


def test_only_listed_plugins_load(entry_points: list[FakeEntryPoint],
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    entry_points += [FakeEntryPoint("one", plugin_module("one", Histogram), FakeDist("pkg-one")),
                     FakeEntryPoint("two", plugin_module("two", Other), FakeDist("pkg-two"))]
    monkeypatch.setenv("SEQLPD_PLUGINS", "pkg-two")  # a distribution name works too
    assert third_party(entry_points).names("descriptor") == ["fake_other"]
    monkeypatch.setenv("SEQLPD_PLUGINS", "")
    assert third_party(entry_points).names("descriptor") == []


def test_builtin_plugin_can_be_disabled_by_module_name(
        entry_points: list[FakeEntryPoint], monkeypatch: pytest.MonkeyPatch,
        tmp_path: Any) -> None:
    (tmp_path / "fake_builtin_plugin.py").write_text(
        "from seqlpd.plugins.hookspecs import hookimpl\n"
        "from tests._plugin_fakes import Histogram\n"
        "@hookimpl\n"
        "def register_descriptors(register):\n"
        "    register(Histogram)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    pm, infos, broken = load_plugins(default_plugins=("fake_builtin_plugin", "no_such_module"))
    reg = registry_from_manager(pm, infos, broken)
    assert reg.get("descriptor", "fake_hist").distribution == "seqlpd"
    assert [b.name for b in reg.broken] == ["no_such_module"]
    monkeypatch.setenv("SEQLPD_DISABLE_PLUGINS", "fake_builtin_plugin, no_such_module")
    pm, infos, broken = load_plugins(default_plugins=("fake_builtin_plugin", "no_such_module"))
    assert not infos and not broken


def test_tracing_logs_hook_calls(monkeypatch: pytest.MonkeyPatch,
                                 caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setenv("SEQLPD_TRACE_PLUGINS", "1")
    pm = new_manager()
    pm.register(plugin_module("t", Histogram), name="traced")
    with caplog.at_level(logging.DEBUG, logger="seqlpd.plugins.manager"):
        registry_from_manager(pm, {"traced": PluginInfo("traced", "pkg-t", "1")})
    assert "register_descriptors" in caplog.text


def test_build_validates_params_and_suggests_names(entry_points: list[FakeEntryPoint]) -> None:
    entry_points.append(FakeEntryPoint("one", plugin_module("one", Histogram), FakeDist("p1")))
    reg = third_party(entry_points)
    assert reg.build("descriptor", "fake_hist", bins=4).dim == 4
    with pytest.raises(ConfigError, match="did you mean 'bins'"):
        reg.build("descriptor", "fake_hist", binz=4)
    with pytest.raises(RegistryError, match=r"did you mean 'fake_hist'.*available: fake_hist"):
        reg.get("descriptor", "fake_hsit")


def test_spec_lists_parameters_with_defaults(entry_points: list[FakeEntryPoint]) -> None:
    entry_points.append(FakeEntryPoint("one", plugin_module("one", Histogram), FakeDist("p1")))
    spec = third_party(entry_points).get("descriptor", "fake_hist")
    d = spec.to_dict()
    assert (d["distribution"], d["version"], d["params"]) == ("p1", "1.0", {"bins": 8})
    assert d["parameters"][0] == {"name": "bins", "type": "integer", "default": 8,
                                  "required": False, "constraints": {}, "description": ""}
