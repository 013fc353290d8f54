"""The run folder: ``<out>/<name>/<timestamp>/`` with a ``latest`` link.

Results are written into ``<timestamp>.partial`` and renamed when the run succeeds, so a
crashed run never leaves a folder that looks complete.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import yaml

from seqlpd.errors import DataError


def check_results_root(out: Path) -> None:
    """Fail before any work if results cannot be written under ``out``: an existing file, a
    folder that cannot be created, or one that is not writable. Nothing is created: a run
    that fails later leaves no empty folder behind."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DataError(f"--out {out}: a file, not a folder; results go in <out>/<name>/")
    if not out.exists():
        base = next(d for d in out.absolute().parents if d.exists())
        if not base.is_dir():
            raise DataError(f"--out {out}: {base} is a file, not a folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise DataError(f"--out {out}: cannot create it, {base} is not writable")
        return
    try:
        probe = out / f".seqlpd-write-probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise DataError(f"--out {out}: cannot write results there ({exc.strerror or exc})"
                        ) from exc


class RunFolder:
    """Where one run writes its results."""

    def __init__(self, out: Path, name: str) -> None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        base = Path(out) / name
        final = base / stamp
        n = 1
        while final.exists() or final.with_name(final.name + ".partial").exists():
            final = base / f"{stamp}-{n}"
            n += 1
        self.final = final
        self.path = final.with_name(final.name + ".partial")
        #: the folders this run creates, deepest first: a failed run removes the empty ones
        self._created = [d for d in (self.path, *self.path.parents) if not d.exists()]
        self.path.mkdir(parents=True)

    def write_json(self, name: str, data: Any) -> Path:
        """Write ``data`` as indented JSON."""
        p = self.path / name
        p.write_text(json.dumps(data, indent=2, sort_keys=True, allow_nan=True) + "\n")
        return p

    def write_yaml(self, name: str, data: Any) -> Path:
        """Write ``data`` as YAML (the resolved config)."""
        p = self.path / name
        p.write_text(yaml.safe_dump(data, sort_keys=False))
        return p

    def write_csv(self, name: str, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
        """Write a CSV file with a header row."""
        p = self.path / name
        with p.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)
        return p

    def publish(self, metrics: Any, config: Any) -> Path:
        """Write ``metrics.json`` and the resolved ``config.yaml``, then :meth:`finish`."""
        self.write_json("metrics.json", metrics)
        self.write_yaml("config.yaml", config)
        return self.finish()

    def finish(self) -> Path:
        """Publish the run: rename to its final name and point ``latest`` at it."""
        os.replace(self.path, self.final)
        latest = self.final.parent / "latest"
        tmp = self.final.parent / f".latest-{os.getpid()}"
        if tmp.is_symlink() or tmp.exists():
            tmp.unlink()
        tmp.symlink_to(self.final.name)
        os.replace(tmp, latest)
        self.path = self.final
        return self.final

    def abandon(self) -> None:
        """Remove a failed run's partial folder, and the folders above it that the run
        created when they are left empty."""
        shutil.rmtree(self.path, ignore_errors=True)
        for folder in self._created[1:]:
            try:
                folder.rmdir()
            except OSError:  # not empty: another run writes there too
                break
