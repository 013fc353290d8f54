"""``seqlpd synth``: simulate a LiDAR drive into a KITTI-layout folder."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    """Add the ``synth`` command."""

    @app.command()
    def synth(
        out: Path = typer.Option(..., "--out", help="Output folder (new or empty)."),
        seed: int = typer.Option(0, "--seed", help="World and drive seed."),
        frames: int = typer.Option(
            200, "--frames", help="Number of scans (0: whole demo route or trajectory)."),
        route: str = typer.Option("procedural", "--route", help="procedural | demo."),
        trajectory: Path | None = typer.Option(
            None, "--trajectory", help="KITTI camera poses file to follow (e.g. poses/08.txt)."),
        sensor: str = typer.Option("vlp16", "--sensor", help="vlp16 | hdl64."),
        workers: int | None = typer.Option(None, "--workers", help="Processes (default: CPUs)."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Reuse a non-empty folder."),
    ) -> None:
        """Simulate a drive through a procedural world (or along a real KITTI trajectory)."""
        from seqlpd.sim import simulate

        folder = simulate(seed, frames, out, route=route, trajectory=trajectory,
                          sensor=sensor, workers=workers, overwrite=overwrite)
        n = len(list((folder / "velodyne").glob("*.bin")))
        typer.echo(f"wrote {n} scans to {folder}")
