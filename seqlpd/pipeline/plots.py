"""PNG figures of a run: PR curve, difference matrix, trajectory with loops."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.eval.loop_closure import PRCurve


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_pr(curve: PRCurve, path: Path, title: str) -> None:
    """Precision against recall."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(curve.recall, curve.precision, lw=2)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_difference_matrix(descriptors: np.ndarray, path: Path, max_size: int = 1500) -> None:
    """L2 distances between all frames (subsampled evenly above ``max_size``)."""
    plt = _plt()
    step = max(1, int(np.ceil(len(descriptors) / max_size)))
    x = descriptors[::step].astype(np.float64)
    sq = (x * x).sum(1)
    d = np.sqrt(np.maximum(sq[:, None] + sq[None] - 2 * x @ x.T, 0))
    fig, ax = plt.subplots(figsize=(5, 5))
    im = ax.imshow(d, cmap="viridis", origin="upper")
    ax.set_xlabel(f"database frame (/{step})")
    ax.set_ylabel(f"query frame (/{step})")
    ax.set_title("difference matrix (L2)")
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_trajectory(xy: np.ndarray, true_pairs: np.ndarray, tp: np.ndarray, fp: np.ndarray,
                    path: Path) -> None:
    """The path, true loop frames, and accepted detections (true in green, false in red)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(xy[:, 0], xy[:, 1], color="0.6", lw=1, label="trajectory")
    if true_pairs.size:
        q = np.unique(true_pairs[:, 0])
        ax.scatter(xy[q, 0], xy[q, 1], s=10, color="tab:blue", label="true loop frames")
    for pairs, colour, label in ((tp, "tab:green", "detected, correct"),
                                 (fp, "tab:red", "detected, wrong")):
        if pairs.size:
            for a, b in pairs[:400]:
                ax.plot(xy[[a, b], 0], xy[[a, b], 1], color=colour, lw=0.6, alpha=0.7)
            ax.scatter(xy[pairs[:, 0], 0], xy[pairs[:, 0], 1], s=6, color=colour, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_pose_errors(translation: np.ndarray, rotation: np.ndarray, tol_m: float,
                     tol_deg: float, path: Path) -> None:
    """Each verified closure's pose error against the ground truth, with the tolerances."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 4))
    ok = (translation <= tol_m) & (rotation <= tol_deg)
    ax.scatter(translation[ok], rotation[ok], s=8, color="tab:green", label="pose right")
    ax.scatter(translation[~ok], rotation[~ok], s=8, color="tab:red", label="pose wrong")
    ax.axvline(tol_m, color="0.4", lw=0.8, ls="--")
    ax.axhline(tol_deg, color="0.4", lw=0.8, ls="--")
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_xlabel("translation error [m]")
    ax.set_ylabel("rotation error [deg]")
    ax.set_title(f"{int(ok.sum())} of {ok.size} verified closures within "
                 f"{tol_m:g} m / {tol_deg:g} deg", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
