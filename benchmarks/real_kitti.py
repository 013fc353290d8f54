"""Real KITTI sequences through seqlpd: BEV density images (00, 05) described by
``bev_polar``, and OverlapTransformer descriptors (05, 06), each matched single-frame and by
SeqSLAM around the nearest-neighbour coarse step, with one config per row in configs/real/.

Recall@1 is over the queries that have a loop (4 m, 50 frames back): whether the single-frame
matcher's best candidate is a true match. ms/query is the median of coarse + fine step.

    python benchmarks/real_kitti.py
    python benchmarks/real_kitti.py --configs kitti05_bev kitti05_bev_single
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

CONFIGS = ["kitti00_bev_single", "kitti00_bev", "kitti05_bev_single", "kitti05_bev",
           "kitti05_overlaptransformer_single", "kitti05_overlaptransformer",
           "kitti06_overlaptransformer_single", "kitti06_overlaptransformer"]


def run(name: str) -> dict[str, Any]:
    """One config's metrics, Recall@1 and per-query time."""
    from seqlpd.ablation.stages import candidate_recall
    from seqlpd.pipeline import Pipeline

    pipe = Pipeline.from_config(ROOT / "configs" / "real" / f"{name}.yaml")
    pipe.cfg.runtime.progress = False
    dataset = pipe.open_dataset()
    t0 = time.perf_counter()
    res = pipe.run(dataset)
    m, tm = res.metrics, res.metrics["timing_ms"]
    rec = candidate_recall(dataset, pipe.resolved, res.results)
    return {"config": name, "max_f1": m["max_f1"], "recall_at_100_precision":
            m["recall_at_100_precision"], "recall_at_1": rec.get("recall_at_1"),
            "n_queries": m["n_queries"], "n_loop_queries": m["n_true_loops"],
            "ms_per_query": tm.get("coarse", {}).get("median", 0.0)
            + tm.get("fine", {}).get("median", 0.0),
            "describe_ms_per_frame": tm.get("describe", {}).get("median", 0.0),
            "wall_s": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=CONFIGS)
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    args.json = _common.prepare_output(args.json or _common.RESULTS / "real_kitti.json")
    if args.setup_only:
        return
    rows = []
    print(_common.machine())
    for name in args.configs:
        rows.append(run(name))
        r = rows[-1]
        print(f"{name:36s} max F1 {r['max_f1']:.3f}  R@100%P {r['recall_at_100_precision']:.3f}"
              f"  Recall@1 {r['recall_at_1']:.3f}  {r['ms_per_query']:.2f} ms/query", flush=True)
    args.json.write_text(json.dumps(rows, indent=2, default=float) + "\n")



if __name__ == "__main__":
    main()
