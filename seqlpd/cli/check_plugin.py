"""``seqlpd check-plugin``: run the conformance kit on registered components, print a table."""

from __future__ import annotations

import json

import typer

from seqlpd.errors import ConfigError, RegistryError, available, did_you_mean

_STYLE = {"pass": "green", "fail": "bold red", "info": "cyan", "skip": "yellow"}


def _parse_sets(items: list[str]) -> dict[str, object]:
    import yaml

    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set expects key=value, got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def check_plugin_cmd(
    name: str = typer.Argument(..., help="component name, or a plugin / distribution name"),
    kind: str | None = typer.Option(None, "--kind", help="only components of this kind"),
    sets: list[str] = typer.Option([], "--set", help="component parameter key=value"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
) -> None:
    """Run the conformance checks on NAME and print them; exit 1 if any check fails."""
    from seqlpd.plugins.registry import get_registry
    from seqlpd.testing import check_component

    params = _parse_sets(sets)
    reg = get_registry()
    if kind is not None and kind not in reg.kinds():
        raise RegistryError(f"unknown kind '{kind}'{did_you_mean(kind, reg.kinds())}; "
                            f"{available(reg.kinds())}")
    specs = reg.find(name, kind) or [
        s for s in reg.specs.values()
        if name in (s.plugin, s.distribution) and kind in (None, s.kind)]
    if not specs:
        names = sorted({n for _, n in reg.specs} | {s.distribution for s in reg.specs.values()})
        broken = [b for b in reg.broken if name in (b.name, b.distribution)]
        hint = "".join(f"; plugin '{b.name}' is broken: {b.error}" for b in broken)
        raise RegistryError(f"no registered component or plugin '{name}'"
                            f"{did_you_mean(name, names)}; {available(names)}{hint}")
    results = [(s, r) for s in specs for r in check_component(s.cls, **params)]
    failed = [r for _, r in results if not r.passed]
    if as_json:
        typer.echo(json.dumps([{"kind": s.kind, **r.to_dict()} for s, r in results], indent=2))
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"conformance: {name}")
        for col in ("kind", "component", "check", "status", "detail"):
            table.add_column(col)
        for s, r in results:
            st = _STYLE[r.status]
            table.add_row(s.kind, r.component, r.check, f"[{st}]{r.status}[/{st}]", r.message)
        console = Console()
        console.print(table)
        console.print(f"{len(results) - len(failed)} of {len(results)} checks passed or "
                      f"reported; {len(failed)} failed")
    if failed:
        raise typer.Exit(code=1)


def register(app: typer.Typer) -> None:
    """Add ``seqlpd check-plugin`` to the app."""
    app.command("check-plugin")(check_plugin_cmd)
