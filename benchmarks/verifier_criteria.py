"""Which acceptance test a registration verifier should use: candidate criteria measured on
the candidates a pipeline really proposes, against pose ground truth.

For each query of a simulated drive, the pipeline (``configs/m2dp.yaml`` unless ``--config``)
proposes its ``--top`` best candidates. Each pair is registered by the ``gicp`` verifier
from the yaw the descriptor estimates, as the pipeline seeds it (or, for a descriptor without
one or with ``--headings N``, from N evenly spaced yaws), aligned on coarse voxels and refined
down to its resolution; both sides are the points a map stores (``--query raw``: the query's
raw scan). These
statistics of the pose it finds are recorded:

* ``fit_all``   share of all query points with a match-scan point within 1 m (the old test);
* ``fit_ng``    the same over non-ground points only (RANSAC ground plane removed);
* ``bidir_ng``  the smaller of ``fit_ng`` query->match and match->query;
* ``gain_ng``   ``fit_ng`` after alignment minus ``fit_ng`` of the identity transform;

with the labels ``place_ok`` (within the evaluation radius) and ``pose_ok`` (within 1 m and
2 degrees of the ground truth). ``--analyse`` turns the JSON lines into precision and recall
per criterion and threshold.

    python benchmarks/verifier_criteria.py --drive demo:7 --out benchmarks/results/vc_demo7.jsonl
    python benchmarks/verifier_criteria.py --drive kitti05:11:3:hdl64 --config demo.yaml
    python benchmarks/verifier_criteria.py --analyse benchmarks/results/vc_*.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

DRIVES = {"demo": {"route": "demo"},
          "kitti00": {"trajectory": "../shared/data/kitti_poses/00.txt"},
          "kitti05": {"trajectory": "../shared/data/kitti_poses/05.txt"},
          "kitti08": {"trajectory": "../shared/data/kitti_poses/08.txt"}}


def parse_drive(spec: str) -> dict[str, Any]:
    """``NAME:SEED[:STRIDE[:SENSOR]]`` -> a sim dataset block (STRIDE: every STRIDE-th pose
    of the path; SENSOR: one the simulator knows, such as ``hdl64``)."""
    parts = spec.split(":")
    name, seed = [*parts, ""][:2]
    stride, sensor = [*parts[2:], "", ""][:2]
    if name not in DRIVES or not seed.isdigit() or len(parts) > 4 or \
            (len(parts) > 2 and not stride.isdigit()):
        raise SystemExit(f"--drive {spec!r}: expected NAME:SEED[:STRIDE[:SENSOR]] with NAME in "
                         f"{sorted(DRIVES)} and SEED, STRIDE whole numbers")
    params: dict[str, Any] = {**DRIVES[name], "seed": int(seed)}
    if stride:
        params["stride"] = int(stride)
    if sensor:
        params["sensor"] = sensor
    return {"type": "sim", "params": params}


def candidates(config: str, dataset: dict[str, Any], top: int
               ) -> tuple[Any, Any, np.ndarray, list[Any]]:
    """The pipeline, its dataset, descriptors and results with ``top`` candidates per query."""
    from seqlpd.assembly import assemble
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline

    _, cfg = load_config(config)
    cfg["dataset"] = dataset
    cfg["runtime"] = {"progress": False, "plots": False}
    cfg["online"] = {**cfg.get("online", {}), "verify_top": top}
    cfg["verifier"] = None
    pipe = Pipeline(assemble(cfg))
    ds = pipe.open_dataset()
    desc = pipe.describe(ds)
    pipe.build_index(desc, dataset=ds)
    pipe.verification.candidates_per_query = top
    return pipe, ds, desc, pipe.match_all(desc, ds)


class Registrar:
    """The ``gicp`` verifier's registration (its seeds and pyramid), then the statistics."""

    def __init__(self, headings: int) -> None:
        from seqlpd.verification.gicp import GICPVerifier

        self.v = GICPVerifier(headings=headings, criterion="structure", min_inlier_ratio=0.0)

    def run(self, q: np.ndarray, m: np.ndarray, yaw: float | None) -> dict[str, Any]:
        from scipy.spatial import cKDTree

        res = self.v.verify(q, m, initial_yaw=yaw)
        T = res.relative_pose if res.relative_pose is not None else np.eye(4)
        v = self.v
        q_ng, m_ng = v._fitness_points(_xyz(q)), v._fitness_points(_xyz(m))
        q_all = _voxel(_xyz(q), v.params.downsampling_resolution)
        m_all = _voxel(_xyz(m), v.params.downsampling_resolution)
        f_ng = v._fitness(T, q_ng, cKDTree(m_ng))
        return {"T": T.tolist(), "fit_ng": f_ng,
                "fit_all": v._fitness(T, q_all, cKDTree(m_all)),
                "bidir_ng": min(f_ng, v._fitness(np.linalg.inv(T), m_ng, cKDTree(q_ng))),
                "gain_ng": f_ng - v._fitness(np.eye(4), q_ng, cKDTree(m_ng)),
                "n_ng": len(q_ng)}


def _xyz(pts: np.ndarray) -> np.ndarray:
    return np.asarray(pts)[:, :3].astype(np.float64)


def _voxel(pts: np.ndarray, res: float) -> np.ndarray:
    key = np.floor(pts / res).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return pts[np.sort(first)].astype(np.float64)


def collect(args: argparse.Namespace) -> None:
    from seqlpd.data.groundtruth import loop_ground_truth
    from seqlpd.eval.poses import pose_errors
    from seqlpd.verification.candidates import stride_points

    block = parse_drive(args.drive)
    pipe, ds, desc, results = candidates(args.config, block, args.top)
    yaw_of = pipe.assembly.descriptor.relative_yaw
    online = pipe.assembly.online

    def stored(points: np.ndarray) -> np.ndarray:
        # what a map keeps of a scan, and so what the pipeline verifies with
        return stride_points(points, online.keep_points, online.keep_voxel)

    poses = np.asarray(ds.poses)
    gt = loop_ground_truth(poses, radius=4.0, min_gap_frames=50)
    rng = np.random.default_rng(0)
    loop_q = [r for r in results if r.best and gt.query_has_loop[r.query]]
    other_q = [r for r in results if r.best and not gt.query_has_loop[r.query]]
    take = min(len(loop_q), args.max_queries * 2 // 3)
    picked = list(rng.choice(len(loop_q), take, replace=False)) if take else []
    sel = [loop_q[i] for i in picked]
    n_other = min(len(other_q), args.max_queries - len(sel))
    sel += [other_q[i] for i in rng.choice(len(other_q), n_other, replace=False)]
    reg = Registrar(args.headings or 12)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w") as f:
        f.write(json.dumps({"drive": args.drive, "config": args.config, "query": args.query,
                            "headings": args.headings,
                            "n_frames": len(ds),
                            "n_loop_queries": int(gt.query_has_loop.sum()),
                            "n_loop_queries_sampled": len(picked),
                            "n_loop_queries_with_candidates": len(loop_q)}) + "\n")
        for r in sorted(sel, key=lambda r: r.query):
            q_pts = stored(ds[r.query].points) if args.query == "stored" else \
                np.asarray(ds[r.query].points)
            for rank, c in enumerate(r.candidates):
                t0 = time.perf_counter()
                yaw = None if args.headings else yaw_of(desc[r.query], desc[c.index])
                st = reg.run(q_pts, stored(ds[c.index].points), yaw)
                ms = (time.perf_counter() - t0) * 1000
                tr, rot = pose_errors(np.array(st["T"])[None], np.array([r.query]),
                                      np.array([c.index]), poses)
                st.update(query=r.query, match=c.index, rank=rank, score=r.score,
                          has_loop=bool(gt.query_has_loop[r.query]),
                          place_ok=bool(gt.is_match(np.array([r.query]),
                                                    np.array([c.index]))[0]),
                          pose_ok=bool(tr[0] <= 1.0 and rot[0] <= 2.0),
                          trans_err=float(tr[0]), rot_err=float(rot[0]), ms=ms)
                del st["T"]
                f.write(json.dumps(st) + "\n")
                f.flush()


def accepted(rows: list[dict[str, Any]], crit: str, thr: float, k: int,
             gate: float = -np.inf) -> list[dict[str, Any]]:
    """Per query whose best score reaches ``gate``: the first of its ``k`` best candidates
    whose ``crit`` reaches ``thr`` (what a verifier with ``verify_top=k`` accepts)."""
    by_query: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        if r["rank"] < k and r["score"] >= gate:
            by_query.setdefault(r["query"], []).append(r)
    hits = (next((r for r in sorted(c, key=lambda r: r["rank"]) if r[crit] >= thr), None)
            for c in by_query.values())
    return [h for h in hits if h is not None]


def analyse(paths: list[str], at: list[float]) -> None:
    """Per file: each criterion's separation and its best threshold at precision >= 0.99;
    then ``fit_ng`` at the thresholds ``at`` (top 1, behind the config's score gate)."""
    from seqlpd.config.loader import load_config

    for p in paths:
        lines = Path(p).read_text().splitlines()
        head, rows = json.loads(lines[0]), [json.loads(x) for x in lines[1:]]
        top1 = [r for r in rows if r["rank"] == 0]
        n_loop = sum(r["has_loop"] for r in top1)
        print(f"\n{p}: {head['drive']}, {len(top1)} queries ({n_loop} with a loop), "
              f"{len(rows)} pairs; median {np.median([r['ms'] for r in rows]):.0f} ms/pair")
        for crit in ("fit_all", "fit_ng", "bidir_ng", "gain_ng"):
            right = [r[crit] for r in rows if r["pose_ok"]]
            wrong = [r[crit] for r in rows if not r["pose_ok"]]
            print(f"  {crit:10s} pose-right pairs: lowest {min(right, default=np.nan):.3f}; "
                  f"pose-wrong pairs: highest {max(wrong, default=np.nan):.3f}")
            best = None
            for thr in np.unique(np.round([r[crit] for r in rows], 3)):
                for k in (1, 3):
                    acc = accepted(rows, crit, thr, k)
                    if not acc:
                        continue
                    prec = np.mean([a["pose_ok"] for a in acc])
                    rec = sum(a["pose_ok"] and a["has_loop"] for a in acc) / max(n_loop, 1)
                    if prec >= 0.99 and (best is None or rec > best[2]):
                        best = (thr, k, rec, prec, len(acc))
            print(f"  {crit:10s} precision>=0.99: " + (
                "never" if best is None else
                f"thr {best[0]:.3f} top{best[1]}: recall {best[2]:.3f}, precision "
                f"{best[3]:.3f}, {best[4]} accepted"))
        threshold = load_config(head.get("config", "m2dp.yaml"))[1].get("online", {}).get(
            "threshold")
        gate = -np.inf if threshold is None else threshold
        for thr in at:
            acc = accepted(rows, "fit_ng", thr, 1, gate)
            wrong = sum(not a["pose_ok"] for a in acc)
            rec = sum(a["pose_ok"] and a["has_loop"] for a in acc) / max(n_loop, 1)
            print(f"  fit_ng >= {thr:.3f}, top1, score >= {gate}: {len(acc)} accepted, "
                  f"{wrong} with a wrong pose, recall {rec:.3f}")


def main(argv: list[str] | None = None) -> None:
    """Collect one drive's candidate statistics, or analyse collected files."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drive", help="NAME:SEED, e.g. demo:7 or kitti05:11")
    ap.add_argument("--config", default="m2dp.yaml")
    ap.add_argument("--top", type=int, default=3)
    ap.add_argument("--headings", type=int, default=0,
                    help="seed every pair from N evenly spaced yaws (default 0: from the "
                    "descriptor's yaw when it has one, else 12 yaws, as the pipeline does)")
    ap.add_argument("--query", choices=("stored", "raw"), default="stored",
                    help="verify from the query's stored points, as the pipeline does, or "
                    "from its raw scan (the rule before 2026-12-25); candidates are always "
                    "their stored points")
    ap.add_argument("--max-queries", type=int, default=450)
    ap.add_argument("--out", type=Path, default=None,
                    help="default: benchmarks/results/verifier_criteria.jsonl")
    ap.add_argument("--analyse", nargs="*")
    ap.add_argument("--at", type=float, action="append", default=None,
                    help="with --analyse: report fit_ng at this threshold (repeatable; "
                    "default 0.6, 0.65 and 0.7, the gicp default)")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    if not args.analyse:
        if not args.drive:
            ap.error("--drive is required unless --analyse")
        parse_drive(args.drive)  # a wrong spec fails now
        args.out = _common.prepare_output(args.out or _common.RESULTS / "verifier_criteria.jsonl")
    if args.setup_only:
        return
    if args.analyse:
        analyse(args.analyse, args.at or [0.6, 0.65, 0.7])
    else:
        collect(args)


if __name__ == "__main__":
    main()
