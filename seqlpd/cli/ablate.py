"""``seqlpd ablate SWEEP.yaml``: expand a sweep, run it on cached stages, write the report."""

from __future__ import annotations

from pathlib import Path

import typer


def ablate_cmd(
    sweep_file: Path = typer.Argument(..., help="sweep YAML (see docs/ablation.md)"),
    dry_run: bool = typer.Option(False, "--dry-run", help="list the runs and exit"),
    resume: bool = typer.Option(False, "--resume", help="skip runs that already finished"),
    engine: str = typer.Option("local", "--engine", help="local (process pool) or ray"),
    address: str | None = typer.Option(None, "--address",
                                       help="Ray cluster address (e.g. ray://head:10001)"),
    workers: int | None = typer.Option(None, "--workers", help="local processes (default: "
                                       "one per core)"),
    out: Path | None = typer.Option(None, "--out", help="output folder (default: "
                                    "results/ablations/<sweep name>)"),
) -> None:
    """Run every combination of a sweep and write report.html, table.md/csv, results.json."""
    from seqlpd.ablation.sweep import load_sweep

    sweep = load_sweep(sweep_file)
    if dry_run:
        typer.echo(f"{sweep.name}: {len(sweep.runs)} runs ({sweep.n_excluded} excluded); "
                   f"axes: {', '.join(sweep.axis_names) or '-'}")
        for r in sweep.runs:
            typer.echo(f"  {r.name}")
        return
    from seqlpd.ablation.engines import make_engine
    from seqlpd.ablation.report import write_report
    from seqlpd.ablation.runner import run_sweep

    folder = out or Path("results") / "ablations" / sweep.name
    eng = make_engine(engine, address=address, workers=workers)
    outcome = run_sweep(sweep, folder, eng, resume=resume)
    paths = write_report(sweep, outcome, folder, eng.name)
    c = outcome.counters
    failed = [r["name"] for r in outcome.records if r["status"] != "ok"]
    typer.echo(paths["markdown"].read_text())
    typer.echo(f"{c['runs_executed']} runs executed, {c['runs_skipped']} resumed, "
               f"{len(failed)} failed; descriptor extractions: {c['descriptor_extractions']} "
               f"(pairs: {c['descriptor_pairs']}); clusterings: {c['clusterings']} "
               f"(pairs: {c['clustering_pairs']}); {outcome.seconds:.1f} s")
    typer.echo(f"report: {paths['html']}")
    if failed:
        typer.secho(f"failed runs: {', '.join(failed)}", err=True, fg=typer.colors.RED)
        raise typer.Exit(code=1)


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command("ablate")(ablate_cmd)
