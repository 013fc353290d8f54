"""Results on held-out simulated worlds, in the layout of SeqLPD's Table I.

Recall@1 and Recall@1% (PointNetVLAD protocol, 25 m, ``seqlpd.eval.place_recognition``) for
M2DP, PointNetVLAD and LPD-Light, each as single-frame retrieval and with sequence matching.
The sequence rows use SeqLPD's own 5-consecutive-query variant
(``evaluate_sequence_recall``: a window of 5 consecutive queries succeeds when more than 3 of
them retrieve a true neighbour), not the SeqSLAM matcher.

Data: the simulator's demo route (a block loop, driven again and then back the other way) in
worlds whose seeds no training run used, cut into 4096-point (``--submap-points``)
PointNetVLAD submaps (20 m, every ``--stride`` m). Each drive is split in time into 2 runs;
run r of every world is pooled into run r's database, so each query competes with all
held-out worlds' places.
Learned models resample the submaps to their checkpoint's training size themselves.
``--unit scan`` makes each place one raw scan instead, prepared once as the pipeline's learned
descriptors prepare it (ground removed, resampled to 512 points with seed 0); M2DP then sees
those prepared clouds too, not the raw scans it gets in the pipeline (for that, see
``configs/ablations/table1_raw_scans.yaml``).

    python benchmarks/table1.py [--seeds 300 301 302] [--lpd-light PATH] [--pointnetvlad PATH]

Without checkpoint paths the shipped weights are used (``weights: auto``); untrained rows are
always printed for comparison, with the trained checkpoint's input pipeline (its point count
and whether clouds are turned to a canonical heading), so that the rows differ by training
alone. A second table splits single-frame Recall@1 by revisit direction.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.descriptors.learned import shipped_weights
from seqlpd.eval.place_recognition import (
    evaluate_recall,
    evaluate_sequence_recall,
    sets_from_positions,
)
from seqlpd.plugins.registry import build
from seqlpd.training.data import PlaceSet, sim_places

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common


def describe(name: str, params: dict[str, Any], places: PlaceSet) -> tuple[np.ndarray, float]:
    """Descriptors of all places and the mean ms per cloud (data preparation included)."""
    d = build("descriptor", name, **params)
    t = time.perf_counter()
    out = d.describe(list(places.clouds))
    return np.asarray(out, dtype=np.float64), (time.perf_counter() - t) * 1e3 / len(places)


def recalls(places: PlaceSet, desc: np.ndarray) -> dict[str, float]:
    """Single-frame and sequence Recall@1 / @1%, runs pooled over worlds."""
    runs = [np.flatnonzero(places.run == r) for r in np.unique(places.run)]
    pos = [places.positions[r] for r in runs]
    sets = sets_from_positions(pos, pos, radius=25.0, name="held-out sim")
    per_run = [desc[r] for r in runs]
    single = evaluate_recall(sets, per_run, per_run)
    seq = evaluate_sequence_recall(sets, per_run, per_run, window=5, min_correct=4)
    return {"recall@1": single.recall_at_1, "recall@1%": single.recall_1pct,
            "seq_recall@1": seq.recall_at_1, "seq_recall@1%": seq.recall_1pct,
            "queries": single.n_evaluated, "windows": seq.n_evaluated}


def trained_data_config(name: str, weights: str) -> dict[str, Any]:
    """The ``data`` block a checkpoint (a path, or ``auto`` for the shipped one) was trained
    with; empty when there is none."""
    from seqlpd.descriptors.learned import resolve_weights
    from seqlpd.nn.checkpoint import load_checkpoint

    if weights == "auto":
        if name not in shipped_weights():
            return {}
        weights = name
    try:
        ck = load_checkpoint(resolve_weights(weights, name), architecture=name)
    except Exception as exc:  # the row itself reports the broken checkpoint
        print(f"{name}: cannot read {weights} ({type(exc).__name__}: {exc})")
        return {}
    return dict(ck.config.get("data", {}))


def headings(places: PlaceSet) -> np.ndarray:
    """Driving direction at each place, from its neighbours in the same world and run."""
    out = np.zeros(len(places))
    for w in np.unique(places.world):
        for idx in places.runs_of(int(w)):
            if idx.size < 2:
                continue
            d = np.gradient(places.positions[idx], axis=0)
            out[idx] = np.arctan2(d[:, 1], d[:, 0])
    return out


def by_direction(places: PlaceSet, desc: np.ndarray) -> dict[str, float]:
    """Single-frame Recall@1 split by whether the query drives the way its nearest database
    place was driven (within 90 degrees) or the other way."""
    from scipy.spatial import cKDTree

    heading = headings(places)
    hits: dict[str, list[bool]] = {"same": [], "reverse": []}
    for q_run, db_run in ((0, 1), (1, 0)):
        queries = np.flatnonzero(places.run == q_run)
        db = np.flatnonzero(places.run == db_run)
        tree = cKDTree(places.positions[db])
        dist, near = tree.query(places.positions[queries])
        for q, d, n in zip(queries, dist, near, strict=True):
            if d > 25.0:
                continue
            turn = abs(np.angle(np.exp(1j * (heading[q] - heading[db[n]]))))
            top = db[np.argmin(((desc[db] - desc[q]) ** 2).sum(axis=1))]
            ok = np.linalg.norm(places.positions[top] - places.positions[q]) <= 25.0
            hits["same" if turn < np.pi / 2 else "reverse"].append(bool(ok))
    return {f"recall@1_{k}": 100.0 * float(np.mean(v)) if v else float("nan")
            for k, v in hits.items()} | {f"queries_{k}": len(v) for k, v in hits.items()}


def main(argv: list[str] | None = None) -> None:
    """Describe the held-out places with every row's method and print both tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[300, 301, 302])
    ap.add_argument("--stride", type=float, default=5.0)
    ap.add_argument("--unit", choices=["submap", "scan"], default="submap",
                    help="a held-out place is a 20 m submap, or one raw scan prepared as the "
                    "learned descriptors prepare it in the pipeline (ground removed, resampled "
                    "with seed 0: seqlpd.data.submaps.scan_cloud)")
    ap.add_argument("--sensor", choices=["vlp16", "hdl64"], default="vlp16",
                    help="the simulated LiDAR of the held-out drives")
    ap.add_argument("--submap-points", type=int, default=None,
                    help="points per held-out place (default 4096 for submaps, which the "
                    "learned models resample to their training size, and 512 for scans)")
    ap.add_argument("--lpd-light", default="auto", help="checkpoint path or 'auto'")
    ap.add_argument("--pointnetvlad", default="auto", help="checkpoint path or 'auto'")
    ap.add_argument("--also", nargs=3, action="append", default=[],
                    metavar=("LABEL", "NAME", "PATH"),
                    help="one more trained row (and its untrained twin), e.g. a variant "
                    "recipe: --also 'LPD-Light (random headings)' lpd_light runs/x/best.pt")
    ap.add_argument("--resample-seeds", type=int, nargs="+", default=[0, 1, 2],
                    help="seeds of the learned models' resampling; figures are their mean")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    _common.prepare_output(args.json)
    if args.setup_only:
        return
    logging.basicConfig(level=logging.WARNING)
    import torch

    if args.submap_points is None:
        args.submap_points = 4096 if args.unit == "submap" else 512
    places = sim_places(args.seeds, runs=2, frames=0, num_points=args.submap_points,
                        route="demo", sensors=[args.sensor], stride=args.stride,
                        unit=args.unit)
    n_db = [int((places.run == r).sum()) for r in (0, 1)]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"torch {torch.__version__} ({torch.get_num_threads()} threads), load average "
          f"{os.getloadavg()[0]:.1f}")
    print(f"held-out worlds {args.seeds} (demo route, {args.sensor}), {len(places)} "
          f"{args.unit}s of "
          f"{args.submap_points} points every {args.stride:g} m; database sizes per run {n_db} "
          f"-> Recall@1% uses "
          f"{[max(round(n / 100), 1) for n in n_db]} candidates")
    rows: list[tuple[str, str, dict[str, Any]]] = [
        ("M2DP (MATLAB sign rule)", "m2dp", {"sign_rule": "matlab"}),
        ("M2DP (skew sign rule)", "m2dp", {"sign_rule": "skew"})]
    for label, name, weights in (("PointNetVLAD", "pointnetvlad", args.pointnetvlad),
                                 ("LPD-Light", "lpd_light", args.lpd_light),
                                 *(tuple(a) for a in args.also)):
        # The untrained network gets the trained one's input pipeline, so that the two rows
        # differ by training alone.
        data = trained_data_config(name, weights)
        rows.append((f"{label} (untrained)", name,
                     {"weights": None, "num_points": int(data.get("num_points", 512)),
                      "canonical_yaw": bool(data.get("canonical_yaw", False))}))
        if weights == "auto" and name not in shipped_weights():
            print(f"{label}: no shipped weights and no --{name.replace('_', '-')} PATH; "
                  f"trained row skipped")
            continue
        rows.append((label, name, {"weights": weights}))
    results: dict[str, dict[str, Any]] = {}
    for label, name, params in rows:
        # Learned models resample each submap with a random fill: average over fill seeds,
        # which move single figures by several points.
        # Scans come resampled already (seed 0, as the pipeline's descriptors do it).
        seeds = args.resample_seeds if name != "m2dp" and args.unit == "submap" else [0]
        per_seed = []
        try:
            for seed in seeds:
                extra = {"remove_ground": False, "seed": seed} if name != "m2dp" else {}
                desc, ms = describe(name, {**params, **extra}, places)
                per_seed.append({**recalls(places, desc), **by_direction(places, desc),
                                 "ms_per_cloud": ms})
        except Exception as exc:  # a missing checkpoint should not hide the other rows
            print(f"{label}: skipped ({type(exc).__name__}: {exc})")
            continue
        mean = {k: float(np.mean([r[k] for r in per_seed])) for k in per_seed[0]}
        spread = {k: float(np.ptp([r[k] for r in per_seed])) for k in ("recall@1", "recall@1%")}
        results[label] = {**mean, "spread": spread, "per_seed": per_seed,
                          "resample_seeds": seeds, "params": params}
    print()
    if args.unit == "submap":
        print(f"learned rows: mean over resampling seeds {args.resample_seeds} (Recall@1 "
              f"range in brackets)")
    print("| method | Recall@1 | Recall@1% | with sequence matching: Recall@1 | Recall@1% |")
    print("|---|---|---|---|---|")
    for label, r in results.items():
        rng = f" ({r['spread']['recall@1']:.1f})" if len(r["resample_seeds"]) > 1 else ""
        print(f"| {label} | {r['recall@1']:.1f}{rng} | {r['recall@1%']:.1f} | "
              f"{r['seq_recall@1']:.1f} | {r['seq_recall@1%']:.1f} |")
    print("\nsingle-frame Recall@1 by revisit direction (heading of the query vs its nearest "
          "database place)")
    print("| method | same direction | reverse |")
    print("|---|---|---|")
    for label, r in results.items():
        print(f"| {label} | {r['recall@1_same']:.1f} | {r['recall@1_reverse']:.1f} |")
    first = next(iter(results.values()), None)
    if first is not None:
        print(f"\n{int(first['queries'])} single-frame queries and {int(first['windows'])} 5-query "
              f"windows, summed over the 2 ordered run pairs")
    if args.json:
        protocol = ("PointNetVLAD protocol (25 m, Recall@1 and @1%), demo route, 2 runs per "
                    f"world pooled over worlds, {args.submap_points}-point {args.unit}s every "
                    f"{args.stride:g} m; "
                    "sequence: SeqLPD 5-query windows, >3 of 5 correct")
        args.json.write_text(json.dumps({"seeds": args.seeds, "stride": args.stride,
                                         "unit": args.unit, "sensor": args.sensor,
                                         "protocol": protocol, "results": results}, indent=2))


if __name__ == "__main__":
    main()
