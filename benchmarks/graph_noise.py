"""How accurate ``seqlpd slam``'s loop edges are, and how the pose graph's noise model turns
them into ATE.

Each drive runs once through ``seqlpd slam`` (no level prior, as in ``level_prior.py``).
Printed and written per drive: each verified closure's relative pose against the ground
truth's (translation error, split into planar and vertical, and rotation error), how far the
odometry between the two keyframes of each loop tilts and climbs away from the closure, and,
for each ``--graph`` variant of the pose graph's parameters, the ATE of the odometry and the
closures optimised again, once with the measured loop edges and once with the ground truth's
relative poses in their place (the oracle: what the same loops would give if registration
were exact). When the oracle is far below the measured, the loop edges' errors limit the
correction; when both are close, the graph's noise model, the loops' placement or the
odometry does. For the odometry, each step's translation error against the truth's step is
printed too, and the graph is optimised a third time (measured loops) with the steps that
err by more than ``--bad-step`` metres (failed registrations) replaced by the truth's: when
that alone brings the ATE down, a few local odometry failures, not the loops, limit it.
A fourth optimisation adds 10% more closures between random keyframes, with random poses
(the issue's fault test, as in ``level_prior.py``).

    python benchmarks/graph_noise.py --drive kitti05:11:3:hdl64 \\
        --graph default --graph loop_translation_sigma=0.05,loop_rotation_sigma=0.005
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from bench_slam import parse_drive_args
from level_prior import optimised, slam_once, wrong_loops

#: pose-graph parameters a ``--graph`` variant may set (all floats)
GRAPH_KEYS = ("odometry_rotation_sigma", "odometry_translation_sigma", "loop_rotation_sigma",
              "loop_translation_sigma", "level_sigma", "level_min_drift", "odometry_deviation",
              "deviation_max_drift")


def graph_variant(spec: str) -> dict[str, float]:
    """``default`` or ``KEY=VALUE,...`` -> pose-graph parameter overrides."""
    if spec == "default":
        return {}
    out: dict[str, float] = {}
    for item in spec.split(","):
        key, eq, value = item.partition("=")
        if not eq or key not in GRAPH_KEYS:
            raise ValueError(f"expected 'default' or KEY=VALUE with KEY in {list(GRAPH_KEYS)}, "
                             f"got {item!r}")
        out[key] = float(value)
    return out


#: ``--bad-step`` default: an odometry step whose translation errs by more than this many
#: metres is counted as a failed registration (a 3 m step of the HDL-64 odometry typically
#: errs by a few centimetres)
BAD_STEP_M = 0.5


def relative_error(truth: np.ndarray, estimate: np.ndarray) -> tuple[np.ndarray, float]:
    """``inv(truth) @ estimate`` of two relative poses: its translation and its rotation
    angle in degrees."""
    err = np.linalg.inv(truth) @ estimate
    angle = np.degrees(np.arccos(np.clip((np.trace(err[:3, :3]) - 1) / 2, -1.0, 1.0)))
    return err[:3, 3], float(angle)


def loop_errors(loops: list[tuple[int, int, np.ndarray]], truth: np.ndarray
                ) -> dict[str, float]:
    """Median, 90th percentile and maximum of the loop edges' errors against the truth:
    translation (metres, and its planar and vertical parts) and rotation (degrees)."""
    rows = []
    for q, m, t in loops:
        d, angle = relative_error(np.linalg.inv(truth[m]) @ truth[q], t)
        rows.append((np.linalg.norm(d), np.linalg.norm(d[:2]), abs(d[2]), angle))
    a = np.asarray(rows).reshape(-1, 4)
    out: dict[str, float] = {"n": float(len(a))}
    for j, name in enumerate(("translation_m", "planar_m", "vertical_m", "rotation_deg")):
        col = a[:, j] if len(a) else np.zeros(1)
        out |= {f"{name}_median": float(np.median(col)),
                f"{name}_p90": float(np.percentile(col, 90)), f"{name}_max": float(col.max())}
    return out


def odometry_drift(poses: np.ndarray, loops: list[tuple[int, int, np.ndarray]]
                   ) -> dict[str, float]:
    """What the loop edges say of the odometry: per loop, how far the odometry's relative
    pose between the two keyframes tilts (degrees between their up axes) and climbs
    (metres along the match's up axis) away from the closure's; medians, and the tilt rate
    the pose graph's ``level_min_drift`` is compared with (``PoseGraph.odometry_tilt_rate``,
    in degrees per square root of a keyframe)."""
    from seqlpd.slam.pose_graph import PoseGraph

    graph = PoseGraph()
    for pose in poses:
        graph.add_pose(pose)
    tilt, climb = [], []
    for q, m, t in loops:
        graph.add_loop(q, m, t)
        d = np.linalg.inv(t) @ (np.linalg.inv(poses[m]) @ poses[q])
        tilt.append(np.degrees(np.arccos(np.clip(d[2, 2], -1.0, 1.0))))
        climb.append(abs(d[2, 3]))
    rate = graph.odometry_tilt_rate
    return {"tilt_deg_median": float(np.median(tilt)) if loops else 0.0,
            "climb_m_median": float(np.median(climb)) if loops else 0.0,
            "tilt_deg_per_sqrt_kf": float(np.degrees(rate)) if rate is not None else 0.0}


def step_errors(poses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` translation errors (metres) of each odometry step ``i -> i + 1`` against
    the truth's step."""
    return np.array([np.linalg.norm(relative_error(
        np.linalg.inv(truth[i]) @ truth[i + 1], np.linalg.inv(poses[i]) @ poses[i + 1])[0])
        for i in range(len(poses) - 1)])


def truth_steps(poses: np.ndarray, truth: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The odometry with steps ``i -> i + 1`` for ``i`` in ``steps`` replaced by the truth's,
    every later pose carried on by the odometry's own steps."""
    out = [poses[0]]
    fixed = set(int(i) for i in steps)
    for i in range(len(poses) - 1):
        src = truth if i in fixed else poses
        out.append(out[-1] @ (np.linalg.inv(src[i]) @ src[i + 1]))
    return np.stack(out)


def step_departures(poses: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` metres by which each odometry step ``i -> i + 1`` departs from the step
    before it (0 for the first): what ``PoseGraph.step_deviation`` widens an edge by."""
    rel = [np.linalg.inv(poses[i]) @ poses[i + 1] for i in range(len(poses) - 1)]
    return np.array([0.0] + [float(np.linalg.norm(relative_error(rel[i - 1], rel[i])[0]))
                             for i in range(1, len(rel))])


def loop_free_stretch(step: int, loops: list[tuple[int, int, np.ndarray]]
                      ) -> tuple[int | None, int | None]:
    """The nearest keyframes at or before ``step`` and after ``step + 1`` that a loop edge
    touches (None: no such keyframe): the stretch over which the graph can spread the
    error of the odometry step ``step -> step + 1``."""
    ends = sorted({k for q, m, _ in loops for k in (q, m)})
    before = [k for k in ends if k <= step]
    after = [k for k in ends if k >= step + 1]
    return (before[-1] if before else None), (after[0] if after else None)


def truth_loops(loops: list[tuple[int, int, np.ndarray]], truth: np.ndarray
                ) -> list[tuple[int, int, np.ndarray]]:
    """The same loops with the ground truth's relative poses."""
    return [(q, m, np.linalg.inv(truth[m]) @ truth[q]) for q, m, _ in loops]


def drive_rows(spec: str, config: str, variants: list[str], odometry: dict[str, Any],
               bad_step: float = BAD_STEP_M) -> dict[str, Any]:
    """One run of the drive: its loop-edge and odometry-step errors and the ATE under each
    graph variant."""
    from seqlpd.eval.trajectory import ate_by_axis, ate_rmse

    poses, loops, truth, m = slam_once(spec, config, odometry)
    errors = loop_errors(loops, truth)
    drift = odometry_drift(poses, loops)
    print(f"{spec}: {len(poses)} scans, {len(loops)} loop edges; error median / p90 / max: "
          f"translation {errors['translation_m_median']:.3f} / {errors['translation_m_p90']:.3f}"
          f" / {errors['translation_m_max']:.3f} m (planar median "
          f"{errors['planar_m_median']:.3f}, vertical {errors['vertical_m_median']:.3f}), "
          f"rotation {errors['rotation_deg_median']:.3f} / {errors['rotation_deg_p90']:.3f} / "
          f"{errors['rotation_deg_max']:.3f} deg; ATE odometry {m['ate_odometry_m']:.2f} m; "
          f"odometry against the loops, median: tilt {drift['tilt_deg_median']:.3f} deg, climb "
          f"{drift['climb_m_median']:.3f} m, tilt per sqrt(keyframe) "
          f"{drift['tilt_deg_per_sqrt_kf']:.4f} deg", flush=True)
    steps = step_errors(poses, truth)
    bad = np.flatnonzero(steps > bad_step)
    departures = step_departures(poses)[bad]
    fixed = truth_steps(poses, truth, bad)
    print(f"  odometry steps: error median / p90 / max {np.median(steps):.3f} / "
          f"{np.percentile(steps, 90):.3f} / {steps.max():.3f} m; {len(bad)} above "
          f"{bad_step:g} m (steps {', '.join(f'{i}->{i + 1}' for i in bad)}; their errors "
          f"{', '.join(f'{e:.2f}' for e in steps[bad])} m and departures from the step "
          f"before {', '.join(f'{d:.2f}' for d in departures)} m; the loop edges "
          f"nearest each, before and after: "
          f"{', '.join(str(loop_free_stretch(int(i), loops)) for i in bad)}); ATE of the "
          f"odometry with those steps from the truth {ate_rmse(fixed, truth):.2f} m", flush=True)
    rows = []
    for spec_v in variants:
        params = graph_variant(spec_v)
        sigma = params.pop("level_sigma", 0.0)
        row: dict[str, Any] = {"graph": spec_v}
        for name, odo, edges in (("measured", poses, loops),
                                 ("oracle", poses, truth_loops(loops, truth)),
                                 ("oracle_steps", fixed, loops),
                                 ("faults", poses, loops + wrong_loops(len(poses),
                                                                       len(loops) // 10))):
            g = optimised(odo, edges, sigma, **params)
            axes = ate_by_axis(g.poses, truth)
            row[name] = {"ate_m": ate_rmse(g.poses, truth), **axes,
                         "loop_edges_kept": int((g.loop_weights > 0.5).sum()),
                         "level_sigma_in_use": g.level_sigma_in_use}
        rows.append(row)
        me, orc, st, bad_loops = (row[k] for k in ("measured", "oracle", "oracle_steps",
                                                   "faults"))
        print(f"  graph {spec_v}: ATE measured loops {me['ate_m']:.2f} m (planar "
              f"{me['planar']:.2f}, vertical {me['vertical']:.2f}, {me['loop_edges_kept']} "
              f"kept), oracle loops {orc['ate_m']:.2f} m (planar {orc['planar']:.2f}, vertical "
              f"{orc['vertical']:.2f}, {orc['loop_edges_kept']} kept), measured loops with the "
              f"{len(bad)} failed steps from the truth {st['ate_m']:.2f} m (planar "
              f"{st['planar']:.2f}, vertical {st['vertical']:.2f}); with 10% wrong closures "
              f"{bad_loops['ate_m']:.2f} m", flush=True)
    return {"drive": spec, "n_frames": len(poses), "ate_odometry_m": m["ate_odometry_m"],
            "loop_errors": errors, "odometry_drift": drift,
            "odometry_steps": {"error_m_median": float(np.median(steps)),
                               "error_m_p90": float(np.percentile(steps, 90)),
                               "error_m_max": float(steps.max()), "bad_step_m": bad_step,
                               "bad_steps": bad.tolist(),
                               "bad_step_errors_m": steps[bad].tolist(),
                               "bad_step_departures_m": departures.tolist(),
                               "ate_with_bad_steps_from_truth_m": ate_rmse(fixed, truth)},
            "graphs": rows}


def main(argv: list[str] | None = None) -> None:
    """Every drive, every graph variant; print and write one record per drive."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--graph", action="append", default=None, metavar="default|KEY=VALUE,...",
                    help=f"a pose-graph variant (keys: {', '.join(GRAPH_KEYS)}); repeat")
    ap.add_argument("--bad-step", type=float, default=BAD_STEP_M, metavar="M",
                    help="an odometry step whose translation errs by more than this many "
                    f"metres is a failed registration (default {BAD_STEP_M})")
    args, drives = parse_drive_args(ap, argv, level_sigma=False)
    if not args.bad_step > 0:
        ap.error(f"--bad-step must be > 0 metres, got {args.bad_step}")
    variants = args.graph or ["default"]
    for v in variants:
        try:
            graph_variant(v)
        except ValueError as exc:
            ap.error(f"--graph {v!r}: {exc}")
    out = _common.prepare_output(args.json or _common.RESULTS / "graph_noise.json")
    if args.setup_only:
        return
    print(_common.machine(), flush=True)
    rows = [drive_rows(d, args.config, variants, args.odometry[0], args.bad_step)
            for d in drives]
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
