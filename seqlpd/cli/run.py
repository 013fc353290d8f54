"""``seqlpd run``, ``seqlpd demo`` and ``seqlpd describe``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import typer

from seqlpd.cli.common import check_output_file
from seqlpd.errors import ConfigError, DataError

DEMO_CONFIGS = ("demo.yaml", "demo_single_frame.yaml")


def _metrics_table(rows: list[tuple[str, dict[str, Any], Path | None]]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title="loop closure", title_justify="left")
    for col in ("pipeline", "max F1", "R@100%P", "AP", "queries", "loops", "ms/frame",
                "ms/query"):
        t.add_column(col, overflow="fold")
    for name, m, _ in rows:
        tm = m.get("timing_ms", {})
        match_ms = tm.get("coarse", {}).get("median", 0) + tm.get("fine", {}).get("median", 0)
        t.add_row(name, f"{m.get('max_f1', float('nan')):.3f}",
                  f"{m.get('recall_at_100_precision', float('nan')):.3f}",
                  f"{m.get('average_precision', float('nan')):.3f}", str(m.get("n_queries")),
                  str(m.get("n_true_loops")), f"{tm.get('describe', {}).get('median', 0):.1f}",
                  f"{match_ms:.2f}")
    console = Console(width=max(Console().width, 100))
    console.print(t)
    console.print("ms/frame: descriptor median per frame; ms/query: coarse + fine median")
    for name, _, folder in rows:
        if folder is not None:
            console.print(f"{name}: {folder}")


def run_cmd(
    config: str = typer.Argument(..., help="pipeline YAML (path or built-in name)"),
    data: str | None = typer.Option(None, "--data", help="dataset path, overrides the config"),
    out: Path = typer.Option(Path("results"), "--out", help="results root folder"),
    online: bool = typer.Option(False, "--online", help="feed frames one by one through "
                                "seqlpd.LoopDetector (as a SLAM system would)"),
    threshold: float | None = typer.Option(None, "--threshold", help="online: accept scores "
                                           ">= this"),
    verifier: str | None = typer.Option(None, "--verifier", help="online: verifier (e.g. gicp)"),
) -> None:
    """Run a pipeline and write its results under OUT/<name>/<timestamp>/."""
    from seqlpd.pipeline import Pipeline

    if not online and (threshold is not None or verifier is not None):
        flag = "--threshold" if threshold is not None else "--verifier"
        raise ConfigError(f"{flag} applies to --online runs only; an offline run takes "
                          f"its verifier from the config and reports every threshold")
    if online:
        from seqlpd.online.stream import run_online

        given = {} if threshold is None else {"threshold": threshold}
        folder, m = run_online(config, data, out, verifier=verifier, **given)
        typer.echo(f"{m['n_closures']} closures over {m['n_frames']} frames, "
                   f"{m['ms_per_frame']['median']:.1f} ms/frame median; results in {folder}")
        return
    pipe = Pipeline.from_config(config)
    res = pipe.run(pipe.open_dataset(data), out=out)
    _metrics_table([(pipe.cfg.name, res.metrics, res.folder)])


def demo_cmd(out: Path = typer.Option(Path("results"), "--out", help="results root folder")
             ) -> None:
    """Run SeqLPD and the single-frame baseline on the built-in simulated drive."""
    from seqlpd.pipeline import Pipeline

    rows: list[tuple[str, dict[str, Any], Path | None]] = []
    cache: dict[str, np.ndarray] = {}
    for name in DEMO_CONFIGS:
        pipe = Pipeline.from_config(name)
        key = repr((pipe.resolved.get("dataset"), pipe.resolved["descriptor"]))
        dataset = pipe.open_dataset()
        res = pipe.run(dataset, out=out, descriptors=cache.get(key))
        if key in cache:  # descriptor time belongs to the run that computed them
            res.metrics["timing_ms"]["describe"] = rows[0][1]["timing_ms"]["describe"]
        cache[key] = res.descriptors
        rows.append((pipe.cfg.name, res.metrics, res.folder))
    _metrics_table(rows)


def describe_cmd(
    files: list[Path] = typer.Argument(..., help="scan files (.bin, .pcd, .ply, .npy)"),
    descriptor: str = typer.Option(..., "--descriptor", help="registered descriptor name"),
    set_: list[str] = typer.Option([], "--set", help="parameter as key=value (YAML value)"),
    out: Path = typer.Option(..., "--out", help="output .npy, (B, D) float32"),
) -> None:
    """Write the descriptors of the given scans as a (B, D) array."""
    import yaml

    from seqlpd.assembly import build_block
    from seqlpd.config.schema import ComponentBlock
    from seqlpd.data.formats import read_points

    params: dict[str, Any] = {}
    for item in set_:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set expects key=value, got {item!r}")
        params[key] = yaml.safe_load(value)
    check_output_file(out)
    extractor = build_block("descriptor", ComponentBlock(type=descriptor, params=params))
    clouds = [read_points(f) for f in files]
    desc = extractor.describe(clouds)
    tmp = out.with_name(out.name + ".tmp.npy")
    try:
        np.save(tmp, desc)
        tmp.replace(out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise DataError(f"--out {out}: cannot write the descriptors ({exc.strerror or exc})"
                        ) from exc
    typer.echo(f"wrote {desc.shape[0]}x{desc.shape[1]} descriptors to {out}")


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command("run")(run_cmd)
    app.command("demo")(demo_cmd)
    app.command("describe")(describe_cmd)
