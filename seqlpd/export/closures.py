"""``closures.csv``: one row per closure, with the relative pose when it was verified.

Columns: ``query, match, score, accepted, reverse, fitness`` then the 12 numbers of the
row-major 3x4 relative pose ``T_match_query`` (``r00 .. t2``; empty when not verified). The pose
maps points of the query scan into the match scan's frame.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from seqlpd.errors import DataError
from seqlpd.export.common import atomic_write_text, check_pose
from seqlpd.types import Closure

POSE_COLUMNS = ("r00", "r01", "r02", "t0", "r10", "r11", "r12", "t1", "r20", "r21", "r22", "t2")
HEADER = ("query", "match", "score", "accepted", "reverse", "fitness", *POSE_COLUMNS)


def write_closures_csv(path: str | Path, closures: Sequence[Closure],
                       fitness: Sequence[float] | None = None) -> Path:
    """Write closures (atomically).

    ``fitness`` gives one value per closure; by default a closure's own ``fitness`` attribute
    (the online detector's closures carry one) is used, else the column is empty.
    """
    if fitness is not None and len(fitness) != len(closures):
        raise DataError(f"write_closures_csv: {len(fitness)} fitness values for "
                        f"{len(closures)} closures")
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(HEADER)
    for i, c in enumerate(closures):
        f_i = fitness[i] if fitness is not None else getattr(c, "fitness", None)
        fit = "" if f_i is None else f"{float(f_i):.6g}"
        pose = [""] * 12 if c.relative_pose is None else [
            f"{v:.9g}" for v in check_pose(c.relative_pose, what=f"closure {i}")[:3].ravel()]
        w.writerow([c.query, c.match, f"{c.score:.9g}", int(c.accepted), int(c.reverse), fit,
                    *pose])
    return atomic_write_text(path, buf.getvalue())


def read_closures_csv(path: str | Path) -> list[Closure]:
    """Read a ``closures.csv`` written by :func:`write_closures_csv`."""
    path = Path(path)
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or tuple(rows[0][:len(HEADER)]) != HEADER:
        raise DataError(f"{path}: not a closures.csv; expected header {','.join(HEADER)}")
    out = []
    for n, row in enumerate(rows[1:], start=2):
        try:
            pose = None
            if row[6]:
                pose = np.vstack([np.asarray(row[6:18], dtype=np.float64).reshape(3, 4),
                                  [0.0, 0.0, 0.0, 1.0]])
            out.append(Closure(int(row[0]), int(row[1]), float(row[2]), bool(int(row[3])),
                               bool(int(row[4])), pose))
        except (ValueError, IndexError) as exc:
            raise DataError(f"{path}: line {n} is malformed: {exc}") from exc
    return out
