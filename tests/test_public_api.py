"""The public API that third-party plugins rely on, as used by the example plugin.

If one of these imports breaks, every published plugin breaks with it: change them only with
a deprecation period.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PLUGIN_SRC = REPO / "plugins" / "seqlpd-heightrings"

#: Modules a plugin may import from. Anything else in seqlpd is internal.
PUBLIC_MODULES = {"seqlpd", "seqlpd.core", "seqlpd.plugins.hookspecs", "seqlpd.types",
                  "seqlpd.errors", "seqlpd.testing"}

#: The names the example plugin uses, to be re-exported from ``seqlpd`` itself.
PLUGIN_NAMES = {"DescriptorExtractor", "Matcher", "Params", "hookimpl", "Register", "Candidate",
                "MatchResult", "InputError", "ConfigError", "get_registry", "load_config",
                "LoopDetector", "build"}
#: Names the plugin's tests use from seqlpd.testing (public, but not re-exported at top level).
TESTING_NAMES = {"assert_conforms"}


def test_names_used_by_the_example_plugin_import() -> None:
    from seqlpd import (
        Candidate,
        ConfigError,
        DescriptorExtractor,
        InputError,
        LoopDetector,
        Matcher,
        MatchResult,
        Params,
        build,
        get_registry,
        hookimpl,
        load_config,
    )
    from seqlpd.plugins.hookspecs import Register

    assert issubclass(DescriptorExtractor, object) and issubclass(Matcher, object)
    assert callable(build) and hasattr(LoopDetector, "from_config")
    assert Params.model_config["extra"] == "forbid"
    assert callable(hookimpl) and Register is not None
    assert {"index", "distance", "reverse"} <= set(Candidate.__dataclass_fields__)
    assert {"query", "candidates", "score"} <= set(MatchResult.__dataclass_fields__)
    assert issubclass(InputError, ValueError) and issubclass(ConfigError, ValueError)
    for abstract in ("dim", "_describe", "describe"):
        assert hasattr(DescriptorExtractor, abstract)
    for method in ("fit", "match", "window"):
        assert hasattr(Matcher, method)
    assert callable(get_registry) and callable(load_config)


def _seqlpd_imports() -> list[tuple[str, str, str]]:
    """(file, module, name) of every ``from seqlpd... import name`` in the example plugin."""
    found = []
    for path in sorted(PLUGIN_SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("seqlpd"):
                if node.module.startswith("seqlpd_"):
                    continue
                found += [(path.name, node.module, a.name) for a in node.names]
            elif isinstance(node, ast.Import):
                found += [(path.name, a.name, "") for a in node.names
                          if a.name.split(".")[0] == "seqlpd"]
    return found


def test_example_plugin_imports_only_public_modules_and_they_resolve() -> None:
    imports = _seqlpd_imports()
    if not imports:
        pytest.fail(f"no seqlpd imports found under {PLUGIN_SRC}")
    for file, module, name in imports:
        assert module in PUBLIC_MODULES, f"{file} imports internal module {module}"
        mod = importlib.import_module(module)
        assert not name or hasattr(mod, name), f"{file}: {module}.{name} no longer exists"
    used = {name for _, _, name in imports if name}
    unlisted = used - PLUGIN_NAMES - TESTING_NAMES
    assert not unlisted, f"the example plugin uses names not listed here: {unlisted}"


def test_top_level_package_exports_the_plugin_api() -> None:
    import seqlpd

    exported = set(getattr(seqlpd, "__all__", ()))
    missing = sorted(PLUGIN_NAMES - exported)
    assert not missing, f"seqlpd.__all__ lacks names plugins need: {missing}"
    for name in PLUGIN_NAMES:
        assert getattr(seqlpd, name) is not None
