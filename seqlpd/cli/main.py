"""Entry point of the ``seqlpd`` console script.

Each command lives in its own module under ``seqlpd.cli`` and exposes ``register(app)``.
"""

from __future__ import annotations

import importlib
import logging

import typer

from seqlpd._version import __version__
from seqlpd.cli.common import DEBUG_ENV, SeqlpdGroup, set_debug

#: Modules that add commands to the app, in the order they appear in ``--help``.
COMMAND_MODULES: tuple[str, ...] = (
    "seqlpd.cli.run",
    "seqlpd.cli.plugins",
    "seqlpd.cli.check_plugin",
    "seqlpd.cli.data",
    "seqlpd.cli.synth",
    "seqlpd.cli.ablate",
    "seqlpd.cli.train",
    "seqlpd.cli.slam",
)

app = typer.Typer(name="seqlpd", cls=SeqlpdGroup, no_args_is_help=True, add_completion=False,
                  help="LiDAR loop-closure detection and place recognition (SeqLPD and beyond).")


def _version_callback(value: bool) -> None:
    if value:
        from seqlpd.backends import backend_report

        typer.echo(f"seqlpd {__version__}")
        for name, status in backend_report().items():
            typer.echo(f"  {name}: {status}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True,
                                 help="Show the version and which optional backends import."),
    verbose: int = typer.Option(0, "--verbose", "-v", count=True,
                                help="More logging: -v info, -vv debug."),
    debug: bool = typer.Option(False, "--debug", help="On an error, print the traceback "
                               f"above its one-line message (or set {DEBUG_ENV}=1)."),
) -> None:
    set_debug(debug)
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


for _mod in COMMAND_MODULES:
    importlib.import_module(_mod).register(app)


def main() -> None:
    """Run the CLI."""
    app()
