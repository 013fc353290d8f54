"""Shared CLI plumbing: turning seqlpd errors into one line and exit status 2.

``seqlpd --debug COMMAND`` (or ``SEQLPD_DEBUG=1``) prints the traceback above that line.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer
from typer.core import TyperGroup

from seqlpd.errors import DataError, SeqlpdError

DEBUG_ENV = "SEQLPD_DEBUG"


_debug_flag = False


def set_debug(flag: bool) -> None:
    """Record ``--debug`` (the app's callback does, on every invocation)."""
    global _debug_flag
    _debug_flag = flag


def debug_enabled() -> bool:
    """Whether ``--debug`` was given to the running ``seqlpd`` or ``SEQLPD_DEBUG`` is set."""
    env = os.environ.get(DEBUG_ENV, "").strip().lower()
    return _debug_flag or env not in ("", "0", "false", "no")


def error_line(exc: SeqlpdError) -> str:
    """The one line printed for ``exc``: its message and, when it adds something, its cause."""
    text = str(exc)
    cause = exc.__cause__
    if cause is not None and str(cause) and str(cause) not in text:
        text += f" (caused by {type(cause).__name__}: {cause})"
    return "error: " + " ".join(text.split())


@contextmanager
def user_errors() -> Iterator[None]:
    """Print a seqlpd error as one line on stderr (after its traceback with ``--debug``) and
    exit with status 2."""
    try:
        yield
    except SeqlpdError as exc:
        if debug_enabled():
            typer.echo("".join(traceback.format_exception(exc)).rstrip(), err=True)
        typer.secho(error_line(exc), err=True, fg=typer.colors.RED)
        raise typer.Exit(code=2) from exc


@contextmanager
def os_errors_named() -> Iterator[None]:
    """An OSError (a file that cannot be read or written) as a DataError with its message."""
    try:
        yield
    except OSError as exc:
        raise DataError(str(exc)) from exc


class SeqlpdGroup(TyperGroup):
    """The ``seqlpd`` command group: a seqlpd error from any command becomes one line and
    exit status 2, also from a command that does not catch it itself."""

    def invoke(self, ctx: Any) -> Any:
        """Run the command under :func:`user_errors`."""
        with user_errors():
            return super().invoke(ctx)


def check_output_file(out: Path) -> None:
    """Fail before any work when ``--out`` cannot become the file asked for."""
    if out.is_dir():
        raise DataError(f"--out {out}: a folder, not a file; name the file to write, e.g. "
                        f"{out / 'descriptors.npy'}")
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise DataError(f"--out {out}: {parent} is a file, not a folder")
    if not parent.is_dir():
        raise DataError(f"--out {out}: the folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise DataError(f"--out {out}: the folder {parent} is not writable")
