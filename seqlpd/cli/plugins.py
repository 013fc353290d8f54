"""``seqlpd plugins``: every registered component, where it comes from, and its parameters."""

from __future__ import annotations

import json
from typing import Any

import typer


def plugins_report(details: bool = False) -> dict[str, Any]:
    """The registry as plain data: components, loaded plugins, broken plugins, env vars.
    ``details`` adds each component's ``info()`` (parameter counts of the learned models,
    which imports torch)."""
    from seqlpd.plugins.manager import ENV_DISABLE, ENV_PLUGINS, ENV_TRACE, env_list
    from seqlpd.plugins.registry import get_registry

    reg = get_registry()
    return {
        "components": [reg.specs[k].to_dict(details) for k in sorted(reg.specs)],
        "plugins": [{"plugin": p.name, "distribution": p.distribution, "version": p.version}
                    for p in reg.plugins.values()],
        "broken": [b.to_dict() for b in reg.broken],
        "environment": {v: env_list(v) for v in (ENV_PLUGINS, ENV_DISABLE)}
                       | {ENV_TRACE: env_list(ENV_TRACE)},
    }


def _params_text(params: list[dict[str, Any]]) -> str:
    return "\n".join(f"{p['name']}=" + ("<required>" if p["required"] else repr(p["default"]))
                     for p in params) or "-"


def plugins_cmd(
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
    kind: str | None = typer.Option(None, "--kind", help="only this component kind"),
    details: bool = typer.Option(False, "--details", help="add each component's info(), "
                                 "e.g. the learned models' parameter counts (imports torch)"),
) -> None:
    """List registered components and broken plugins.

    Shows kind, name, distribution, version and parameters with defaults. SEQLPD_PLUGINS
    limits which third-party plugins load, SEQLPD_DISABLE_PLUGINS disables plugins by name,
    SEQLPD_TRACE_PLUGINS=1 logs hook calls (with -vv).
    """
    report = plugins_report(details)
    if kind is not None:
        report["components"] = [c for c in report["components"] if c["kind"] == kind]
    if as_json:
        typer.echo(json.dumps(report, indent=2, sort_keys=False))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="registered components", show_lines=True)
    cols = ["kind", "name", "distribution", "version", "parameters (defaults)", "summary"]
    for col in cols + (["info"] if details else []):
        table.add_column(col)
    for c in report["components"]:
        extra = [json.dumps(c.get("info", {}))] if details else []
        table.add_row(c["kind"], c["name"], c["distribution"], c["version"],
                      _params_text(c["parameters"]), c["summary"], *extra)
    console = Console()
    console.print(table)
    if report["broken"]:
        bt = Table(title="broken plugins (not loaded)", style="red")
        for col in ("plugin", "distribution", "version", "error"):
            bt.add_column(col)
        for b in report["broken"]:
            bt.add_row(b["plugin"], b["distribution"], b["version"], b["error"])
        console.print(bt)


def register(app: typer.Typer) -> None:
    """Add ``seqlpd plugins`` to the app."""
    app.command("plugins")(plugins_cmd)
