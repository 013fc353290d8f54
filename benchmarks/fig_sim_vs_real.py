"""Figure: a simulated VLP-16 scan beside the real one of ../shared/data/lidar_iris.

Writes docs/img/sim_vs_real_vlp16.png (``--out``) and prints beam count, point count and range
statistics for the real scan, the shown simulated scan and 20 simulated scans of the demo drive.

    python benchmarks/fig_sim_vs_real.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "lidar_iris" / "16line.pcd"
OUT = ROOT / "docs" / "img" / "sim_vs_real_vlp16.png"
BINS = np.linspace(0, 60, 61)


def rings(pts: np.ndarray) -> int:
    """Beams seen: elevation clusters holding at least 0.5% of the points."""
    el = np.degrees(np.arctan2(pts[:, 2], np.hypot(pts[:, 0], pts[:, 1])))
    _, counts = np.unique(np.round(el), return_counts=True)
    return int(np.sum(counts > 0.005 * len(pts)))


def stats(name: str, pts: np.ndarray) -> dict[str, float]:
    r = np.linalg.norm(pts[:, :3], axis=1)
    s = {"points": len(pts), "beams": rings(pts), "range_p10": float(np.percentile(r, 10)),
         "range_median": float(np.median(r)), "range_p90": float(np.percentile(r, 90))}
    print(f"{name:28s} " + "  ".join(f"{k}={v:.1f}" if isinstance(v, float) else f"{k}={v}"
                                     for k, v in s.items()))
    return s


def main(argv: list[str] | None = None) -> int:
    """Render the comparison figure and print the statistics; 1 if the real scan is missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"the figure (default: {OUT})")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    out = _common.prepare_output(args.out)
    if args.setup_only:
        return 0
    if not REAL.is_file():
        print(f"real VLP-16 scan not found at {REAL}", file=sys.stderr)
        return 1
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from seqlpd.data.formats import read_pcd
    from seqlpd.sim.scene import build_scene

    real = read_pcd(REAL)
    scene = build_scene(0, 0, "demo")
    frame = 40
    # the real scan comes from a low platform: its -15 deg ring meets the ground at 2.7 m.
    # Render the simulated drive from the same height so the near rings are comparable.
    mount = float(-np.median(real[:, 2][real[:, 2] < np.percentile(real[:, 2], 3)]))
    scene.poses[:, 2, 3] -= scene.sensor.mount_height - mount
    print(f"real sensor height above ground, from its lowest ring: {mount:.2f} m")
    sim = scene.render(frame)
    s_real = stats("real 16line.pcd", real)
    s_sim = stats(f"simulated demo frame {frame}", sim)
    many = [scene.render(i) for i in range(0, len(scene), len(scene) // 20)][:20]
    counts = [len(p) for p in many]
    print(f"20 simulated demo frames: points median {np.median(counts):.0f} "
          f"(min {min(counts)}, max {max(counts)}), beams {sorted({rings(p) for p in many})}")
    h_real, _ = np.histogram(np.linalg.norm(real[:, :3], axis=1), BINS)
    h_sim, _ = np.histogram(np.linalg.norm(np.concatenate(many)[:, :3], axis=1), BINS)
    hr, hs = h_real / h_real.sum(), h_sim / h_sim.sum()
    print(f"range-histogram intersection (1 m bins, 0-60 m), real vs 20 sim frames: "
          f"{np.minimum(hr, hs).sum():.2f}")

    fig, ax = plt.subplots(1, 3, figsize=(16, 5.2))
    for a, pts, title, s in ((ax[0], real, "real VLP-16 (lidar_iris 16line.pcd)", s_real),
                             (ax[1], sim,
                              f"simulated VLP-16 (demo seed 0, frame {frame}, {mount:.2f} m high)",
                              s_sim)):
        r = np.linalg.norm(pts[:, :3], axis=1)
        a.scatter(pts[:, 0], pts[:, 1], s=0.3, c=np.minimum(r, 40), cmap="viridis")
        a.set_xlim(-40, 40)
        a.set_ylim(-40, 40)
        a.set_aspect("equal")
        a.set_title(f"{title}\n{s['points']} points, {s['beams']} beams, "
                    f"median range {s['range_median']:.1f} m", fontsize=9)
        a.set_xlabel("x (m)")
        a.set_ylabel("y (m)")
    centres = 0.5 * (BINS[1:] + BINS[:-1])
    ax[2].step(centres, hr, where="mid", label="real scan")
    ax[2].step(centres, hs, where="mid", label="simulated (20 demo frames)")
    ax[2].set_xlabel("range (m)")
    ax[2].set_ylabel("fraction of points")
    ax[2].set_title("range histogram", fontsize=9)
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
