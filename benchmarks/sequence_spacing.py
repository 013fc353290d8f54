"""One config at two frame spacings: single-frame against sequence matching on simulated
drives at about 1 m per frame and at every third frame (about 3 m).

Each drive is described once per descriptor (stride 1); the stride-3 drive reuses every third
descriptor, which is exactly what describing its scans gives. Every config runs unchanged at
both spacings.

    python benchmarks/sequence_spacing.py --drive demo:503 --drive kitti00:501 \\
        --config demo_single_frame.yaml --config demo.yaml
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common
from verifier_criteria import parse_drive


def main(argv: list[str] | None = None) -> None:
    """Run every config on every drive at strides 1 and 3; print and write the table."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--drive", action="append", default=None, help="NAME:SEED (repeatable)")
    ap.add_argument("--config", action="append", default=None, help="config (repeatable)")
    ap.add_argument("--strides", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    drives = args.drive or ["demo:503"]
    configs = args.config or ["demo_single_frame.yaml", "demo.yaml"]
    for d in drives:
        parse_drive(d)
    out = _common.prepare_output(args.json or _common.RESULTS / "sequence_spacing.json")
    if args.setup_only:
        return
    from seqlpd.assembly import assemble, build_block
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline

    print(_common.machine(), flush=True)
    rows: list[dict[str, Any]] = []
    for spec in drives:
        block = parse_drive(spec)
        cache: dict[str, Any] = {}
        for name in configs:
            _, cfg = load_config(name)
            cfg["runtime"] = {"progress": False, "plots": False}
            for stride in args.strides:
                cfg["dataset"] = {**block, "params": {**block["params"], "stride": stride}}
                pipe = Pipeline(assemble(cfg))
                ds = build_block("dataset", cfg["dataset"])
                key = json.dumps(cfg["descriptor"], sort_keys=True)
                if key not in cache:
                    full = build_block("dataset", {**block, "params": {**block["params"]}})
                    cache[key] = pipe.describe(full)
                t0 = time.perf_counter()
                res = pipe.run(ds, descriptors=cache[key][::stride])
                m, tm = res.metrics, res.metrics["timing_ms"]
                rows.append({"drive": spec, "stride": stride, "config": name,
                             "units": m["sequence_units"], "max_f1": m["max_f1"],
                             "recall_at_100_precision": m["recall_at_100_precision"],
                             "n_queries": m["n_queries"], "n_loop_queries": m["n_true_loops"],
                             "ms_per_query": tm["coarse"]["median"] + tm["fine"]["median"],
                             "seconds": time.perf_counter() - t0})
                r = rows[-1]
                print(f"{spec:12s} x{stride} {name:36s} ({r['units']:6s}) max F1 "
                      f"{r['max_f1']:.3f}  R@100%P {r['recall_at_100_precision']:.3f}  "
                      f"{r['ms_per_query']:.2f} ms/query", flush=True)
    out.write_text(json.dumps(rows, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
