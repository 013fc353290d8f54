"""docs/plugins.md and docs/config_reference.md stay true: hooks documented, example runs,
the reference matches the registered schemas."""

from __future__ import annotations

import inspect
import re
import types
from pathlib import Path

import numpy as np

from seqlpd.docs_gen import config_reference, main
from seqlpd.plugins import hookspecs
from seqlpd.plugins.manager import PluginInfo, new_manager
from seqlpd.plugins.registry import registry_from_manager
from seqlpd.testing import assert_conforms

DOCS = Path(__file__).resolve().parents[1] / "docs"
GUIDE = (DOCS / "plugins.md").read_text()


def test_every_hook_is_documented_with_signature_and_docstring() -> None:
    hooks = [n for n in dir(hookspecs) if n.startswith("register_")]
    assert sorted(hooks) == sorted(hookspecs.HOOK_KINDS)
    for hook in hooks:
        fn = getattr(hookspecs, hook)
        sig = str(inspect.signature(fn)).replace("'", "")
        assert f"def {hook}{sig}" in GUIDE, f"hook {hook} is missing from docs/plugins.md"
        assert (inspect.getdoc(fn) or "").splitlines()[0] in GUIDE, f"{hook} docstring missing"


def test_environment_variables_are_documented() -> None:
    for var in ("SEQLPD_PLUGINS", "SEQLPD_DISABLE_PLUGINS", "SEQLPD_TRACE_PLUGINS"):
        assert f"`{var}" in GUIDE


def test_minimal_example_plugin_registers_and_conforms() -> None:
    block = re.search(r"<!-- example: minimal-plugin -->\s*```python\n(.*?)```", GUIDE, re.S)
    assert block, "the minimal-plugin example block is missing"
    code = block.group(1)
    assert len(code.strip().splitlines()) <= 40, "the minimal example should stay short"
    module = types.ModuleType("docs_example_plugin")
    exec(compile(code, "docs/plugins.md", "exec"), module.__dict__)
    pm = new_manager()
    pm.register(module, name="docs_example")
    reg = registry_from_manager(pm, {"docs_example": PluginInfo("docs_example", "my-desc", "0.1")})
    assert not reg.broken
    spec = reg.get("descriptor", "range_hist")
    results = assert_conforms(spec.cls)
    yaw = next(r for r in results if r.check == "yaw_invariance")
    assert yaw.status == "pass"  # declared, so it is checked, not just reported
    ext = reg.build("descriptor", "range_hist", bins=16)
    cloud = np.random.default_rng(0).uniform(-30, 30, (500, 3)).astype(np.float32)
    out = ext.describe([cloud])
    assert out.shape == (1, 16) and abs(float(out.sum()) - 1.0) < 1e-5


def test_config_reference_is_up_to_date() -> None:
    text = (DOCS / "config_reference.md").read_text()
    assert text == config_reference(), \
        "docs/config_reference.md is stale: run `python -m seqlpd.docs_gen`"
    assert main(["--check", "--out", str(DOCS / "config_reference.md")]) == 0


def test_config_reference_lists_parameters_with_defaults(tmp_path: Path) -> None:
    from seqlpd.plugins.registry import get_registry

    reg = get_registry()
    text = config_reference(reg)
    for spec in reg.specs.values():
        if spec.distribution != "seqlpd":
            assert f"### `{spec.name}` ({spec.kind})" not in text  # third-party: not here
            continue
        assert f"### `{spec.name}` ({spec.kind})" in text
        for p in spec.parameters():
            assert f"| `{p['name']}` |" in text
    stale = tmp_path / "ref.md"
    stale.write_text("old")
    assert main(["--check", "--out", str(stale)]) == 1


def test_minimal_example_plugin_passes_mypy(tmp_path: Path) -> None:
    """The example is what plugin authors copy, so it must type-check as written."""
    from mypy import api

    block = re.search(r"<!-- example: minimal-plugin -->\s*```python\n(.*?)```", GUIDE, re.S)
    assert block
    src = tmp_path / "docs_example_plugin.py"
    src.write_text(block.group(1))
    out, err, status = api.run([str(src), "--strict", "--ignore-missing-imports",
                                "--no-incremental", "--cache-dir", str(tmp_path / "cache")])
    assert status == 0, out + err
    # and the check has teeth: a wrong parameter name is caught
    src.write_text(block.group(1).replace("self.params.bins", "self.params.binz"))
    out, _, status = api.run([str(src), "--strict", "--ignore-missing-imports",
                              "--no-incremental", "--cache-dir", str(tmp_path / "cache")])
    assert status == 1 and "binz" in out
