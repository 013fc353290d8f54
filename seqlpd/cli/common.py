"""Shared CLI plumbing: turning seqlpd errors into a message and a non-zero exit."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import typer

from seqlpd.errors import SeqlpdError


@contextmanager
def user_errors() -> Iterator[None]:
    """Print a seqlpd error (not a traceback) to stderr and exit with status 2."""
    try:
        yield
    except SeqlpdError as exc:
        typer.secho(f"error: {exc}", err=True, fg=typer.colors.RED)
        cause = exc.__cause__
        if cause is not None and str(cause) and str(cause) not in str(exc):
            typer.secho(f"  caused by: {type(cause).__name__}: {cause}", err=True)
        raise typer.Exit(code=2) from exc
