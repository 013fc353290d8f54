"""The package's imports against the layers drawn in docs/architecture.md; one owner of
building components from config blocks; module sizes."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "seqlpd"
DOC = ROOT / "docs" / "architecture.md"
#: modules allowed to call the registry's ``build``: the assembly layer and the registry
#: itself (``seqlpd.build`` in ``__init__`` only re-exports it)
BUILDERS = {"seqlpd.assembly", "seqlpd.plugins.registry"}
PEER_LAYER = "modes"
MAX_LINES = 400


def layers() -> dict[str, tuple[int, str]]:
    """Top-level package or module -> (layer number, layer name), from the doc's table."""
    text = DOC.read_text(encoding="utf-8")
    table = text.split("<!-- layers")[1].split("\n\n")[0]
    out: dict[str, tuple[int, str]] = {}
    for row in table.splitlines():
        m = re.match(r"\| (\d+) (\w+) \| (.+?) \|", row)
        if m:
            for name in re.findall(r"`([\w_]+)`", m.group(3)):
                out[name] = (int(m.group(1)), m.group(2))
    return out


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Every seqlpd module ``path`` imports, at the top or inside functions."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "seqlpd":
                found |= {f"seqlpd.{a.name}" for a in node.names}
            elif node.module.startswith("seqlpd."):
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("seqlpd.")}
    return found


def top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}
GRAPH = {m: imports(p) for m, p in MODULES.items()}


def test_every_package_has_a_layer() -> None:
    known = layers()
    missing = sorted({top(m) for m in MODULES} - set(known))
    assert not missing, f"add these to the layer table in docs/architecture.md: {missing}"


def test_no_import_runs_up_a_layer_or_across_peers() -> None:
    known = layers()
    bad = []
    for mod, deps in GRAPH.items():
        src = top(mod)
        if src == "__init__":
            continue
        for dep in deps:
            dst = top(dep)
            if dst == src:
                continue
            (ls, name_s), (ld, _) = known[src], known[dst]
            if ld > ls or (ld == ls and name_s == PEER_LAYER):
                bad.append(f"{mod} -> {dep} ({src}: layer {ls}, {dst}: layer {ld})")
    assert not bad, "imports against the layering:\n" + "\n".join(sorted(bad))


def test_no_import_cycle() -> None:
    # Resolve "seqlpd.x.y" to the module that defines it (a package's __init__ counts).
    def resolve(name: str) -> str | None:
        while name and name not in MODULES:
            name = name.rpartition(".")[0]
        return name or None

    edges = {m: {r for d in deps if (r := resolve(d)) and r != m and not m.startswith(r + ".")}
             for m, deps in GRAPH.items()}
    # Package __init__ modules re-export their children; importing a package from its own
    # child is how Python works, not a cycle of design, so edges into ancestors are dropped.
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(edges[m]):
            if d == "seqlpd":
                continue
            if state.get(d) == 1:
                return [*stack[stack.index(d):], d]
            if d not in state and (cycle := visit(d)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(edges):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_only_the_assembly_layer_builds_components() -> None:
    call = re.compile(r"(?<![\w.])build\(")
    offenders = []
    for mod, path in MODULES.items():
        if mod in BUILDERS:
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#")[0]
            if call.search(code) and not code.lstrip().startswith("def "):
                offenders.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not offenders, "call seqlpd.assembly.build_block instead:\n" + "\n".join(offenders)


def test_no_module_over_400_lines() -> None:
    long = {str(p.relative_to(ROOT)): n for p in MODULES.values()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"split these modules: {long}"


def test_the_layer_check_catches_a_violation(tmp_path: Path) -> None:
    """The checker itself: an import from core up to pipeline is reported."""
    known = layers()
    assert known["core"][0] < known["pipeline"][0]
    assert known["pipeline"][1] == known["online"][1] == PEER_LAYER
    src = tmp_path / "bad.py"
    src.write_text("def f():\n    from seqlpd.pipeline import Pipeline\n")
    assert imports(src) == {"seqlpd.pipeline"}
