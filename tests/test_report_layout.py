"""The ablation report stays readable with many runs: the PR legend never covers the plot,
and a wide results table scrolls inside the page instead of running off it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from seqlpd.ablation import report

CHROMIUM = Path("/usr/bin/chromium")
N_RUNS = 27  # the size of configs/ablations/matcher_params.yaml


def _records(tmp_path: Path, n: int = N_RUNS) -> list[dict[str, Any]]:
    recs = []
    for i in range(n):
        folder = tmp_path / f"run{i}"
        folder.mkdir()
        r = np.linspace(0, 0.9 - 0.01 * i, 50)
        p = 1.0 - 0.5 * r ** (2 + i % 5)
        np.savetxt(folder / "pr_curve.csv", np.c_[np.linspace(1, 0, 50), p, r], delimiter=",",
                   header="threshold,precision,recall", comments="")
        recs.append({"folder": str(folder), "label": f"ds={i % 9}, vmin={i // 9}",
                     "metrics": {"max_f1": float(0.9 - 0.01 * i)}})
    return recs


def test_pr_legend_is_outside_the_plot_area(tmp_path: Path) -> None:
    made = report.pr_axes("drive", _records(tmp_path))
    assert made is not None
    fig, ax = made
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    plot = ax.get_window_extent()
    overlap_w = min(legend.x1, plot.x1) - max(legend.x0, plot.x0)
    overlap_h = min(legend.y1, plot.y1) - max(legend.y0, plot.y0)
    assert overlap_w <= 0 or overlap_h <= 0, (legend, plot)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(texts) == report.PR_HIGHLIGHT + 1 and texts[0].endswith("more runs")
    assert legend.x1 <= fig.bbox.x1 + 1  # and the legend itself is inside the image
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_wide_report_table_scrolls_in_headless_chromium(tmp_path: Path) -> None:
    if not CHROMIUM.is_file():
        pytest.skip(f"{CHROMIUM} is absent: apt-get install -y chromium to run this test")
    header = ["run", "dataset", *(f"axis_{i}" for i in range(6)), *(f"metric {i}" for i in
                                                                     range(14)), "status"]
    rows = [[f"run_{i:02d}_with_a_long_name", "drive", *range(6), *np.linspace(0, 1, 14),
             "ok"] for i in range(N_RUNS)]
    figure = report.pr_figure("drive", _records(tmp_path))
    assert figure is not None
    sweep = SimpleNamespace(name="wide", description="27 runs")
    outcome = SimpleNamespace(counters={"runs": N_RUNS, "runs_skipped": 0,
                                        "runs_executed": N_RUNS, "descriptor_extractions": 1,
                                        "descriptor_pairs": 1, "clusterings": 0,
                                        "clustering_pairs": 0}, seconds=1.0)
    page = tmp_path / "report.html"
    page.write_text(report._html(sweep, outcome, header, rows,  # type: ignore[arg-type]
                                 [("precision-recall: drive", figure)], [], "local"))
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1000,900",
           "--virtual-time-budget=5000"]
    dom = subprocess.run([*cmd, "--dump-dom", page.as_uri()], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    overflow = re.search(r'data-page-overflow="(\d+)"', dom)
    assert overflow, dom[:300]
    assert int(overflow.group(1)) == 0, "the table runs off the right edge of the page"
    shot = tmp_path / "shot.png"
    subprocess.run([*cmd, f"--screenshot={shot}", page.as_uri()], capture_output=True,
                   timeout=120, check=True)
    assert shot.stat().st_size > 10_000
