"""``seqlpd gt``: loop ground truth of a dataset or a bare KITTI poses file, as CSV."""

from __future__ import annotations

import csv
import io
import logging
from pathlib import Path

import numpy as np
import typer

from seqlpd.cli.common import os_errors_named

logger = logging.getLogger(__name__)


def ground_truth_inputs(data: Path, times: Path | None, params: dict[str, object]) -> tuple[
        np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Positions (or poses), headings and timestamps of DATA: a dataset or a poses file."""
    from seqlpd.data.groundtruth import camera_ground_plane, read_kitti_poses
    from seqlpd.data.open import open_dataset
    from seqlpd.data.poses import read_times
    from seqlpd.errors import DataError

    if data.is_file():
        # A bare KITTI poses file holds camera poses: the ground plane is x-z.
        pos, heading = camera_ground_plane(read_kitti_poses(data))
        t = read_times(times) if times else None
        if t is not None and t.size != len(pos):
            raise DataError(f"{times}: {t.size} timestamps for {len(pos)} poses in {data}")
        return pos, heading, t
    ds = open_dataset(data, **params)
    poses = ds.poses
    t = read_times(times) if times else ds.timestamps
    if poses is not None:
        return poses, None, t
    positions = ds.positions
    if positions is None:
        raise DataError(f"{data}: the dataset has no poses or positions, so no ground truth")
    return np.asarray(positions), None, t


def register(app: typer.Typer) -> None:
    """Add the ``gt`` command."""

    @app.command("gt")
    def gt(
        data: Path = typer.Argument(..., help="Dataset path, or a KITTI camera poses file."),
        out: Path = typer.Option(..., "--out", help="CSV to write."),
        radius: float = typer.Option(4.0, help="Loop radius in metres (ground plane)."),
        min_gap_frames: int = typer.Option(50, help="Minimum index gap of a loop pair."),
        min_gap_seconds: float | None = typer.Option(None, help="Minimum time gap (seconds)."),
        times: Path | None = typer.Option(None, help="Timestamps file (one per line)."),
        published_tr: bool = typer.Option(False, help="KITTI: use the published Tr when "
                                          "calib.txt lacks it."),
        partial: bool = typer.Option(False, help="KITTI: scans are a numbered subset."),
    ) -> None:
        """Write loop pairs: query, match, distance and direction (same/reverse)."""
        from seqlpd.data.groundtruth import loop_ground_truth
        from seqlpd.export.common import atomic_write_text

        params: dict[str, object] = {}
        if published_tr:
            params["published_tr"] = True
        if partial:
            params["partial"] = True
        with os_errors_named():
            pos, heading, t = ground_truth_inputs(data, times, params)
            res = loop_ground_truth(pos, radius=radius, min_gap_frames=min_gap_frames,
                                    min_gap_seconds=min_gap_seconds, timestamps=t,
                                    headings=heading)
            buf = io.StringIO()
            w = csv.writer(buf)
            w.writerow(["query", "match", "distance", "direction"])
            for (q, m), d, r in zip(res.pairs, res.distance, res.reverse, strict=True):
                w.writerow([int(q), int(m), f"{d:.3f}", "reverse" if r else "same"])
            atomic_write_text(out, buf.getvalue())  # a kill mid-write keeps the old file
        typer.echo(f"{len(res.pairs)} loop pairs, {res.n_loop_frames} of {len(res.positions)} "
                   f"frames revisit a place ({int(res.reverse.sum())} reverse pairs) -> {out}")
