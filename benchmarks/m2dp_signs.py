"""M2DP's PCA sign rules by direction of revisit: MATLAB's rule, the skew rule, and the signs
resolved at match time (``sign_rule: match``), each single-frame and with sequence matching,
scored over the same-direction and the reverse loop queries separately.

    python benchmarks/m2dp_signs.py --drive demo:7
    python benchmarks/m2dp_signs.py --drive demo:7 --rules matlab skew match matlab_match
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

RULES = ("matlab", "skew", "match", "matlab_match")
MATCHERS: dict[str, dict[str, Any]] = {
    "single_frame": {"matcher": {"type": "single_frame", "params": {"exclude_recent": 50}},
                     "search": {"mode": "exhaustive"}},
    "seqslam": {"matcher": {"type": "seqslam", "params": {
        "ds": 5, "contrast_window": 0, "min_length": 2, "exclude_recent": 50, "spacing": 4.0,
        "max_frames": 60}}, "search": {"mode": "nearest", "top_k": 50, "spread": 2}},
}


def main(argv: list[str] | None = None) -> None:
    """Describe each drive once per rule, match both ways, print and write the table."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--drive", action="append", default=None, help="NAME:SEED (repeatable)")
    ap.add_argument("--rules", nargs="+", choices=RULES, default=list(RULES))
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    drives = args.drive or ["demo:7"]
    for d in drives:
        parse_drive(d)
    out = _common.prepare_output(args.json or _common.RESULTS / "m2dp_signs.json")
    if args.setup_only:
        return
    from seqlpd.assembly import assemble, build_block
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline

    print(_common.machine(), flush=True)
    rows: list[dict[str, Any]] = []
    for spec in drives:
        ds = build_block("dataset", parse_drive(spec))
        for rule in args.rules:
            desc = None
            for mname, blocks in MATCHERS.items():
                _, cfg = load_config("m2dp_single_frame.yaml")
                cfg.update(blocks, clusterer=None,
                           descriptor={"type": "m2dp", "params": {"sign_rule": rule}},
                           runtime={"progress": False, "plots": False})
                pipe = Pipeline(assemble(cfg))
                t0 = time.perf_counter()
                desc = pipe.describe(ds) if desc is None else desc
                m = pipe.run(ds, descriptors=desc).metrics
                row = {"drive": spec, "sign_rule": rule, "matcher": mname,
                       "max_f1": m["max_f1"], "recall_at_100_precision":
                       m["recall_at_100_precision"], "by_direction": m["by_direction"],
                       "seconds": time.perf_counter() - t0}
                rows.append(row)
                bd = m["by_direction"]
                print(f"{spec:10s} {rule:12s} {mname:12s} all {m['max_f1']:.3f}/"
                      f"{m['recall_at_100_precision']:.3f}  same "
                      f"{bd['same']['max_f1']:.3f}/{bd['same']['recall_at_100_precision']:.3f} "
                      f"(n={bd['same']['n_loop_queries']})  reverse "
                      f"{bd['reverse']['max_f1']:.3f}/"
                      f"{bd['reverse']['recall_at_100_precision']:.3f} "
                      f"(n={bd['reverse']['n_loop_queries']})", flush=True)
    out.write_text(json.dumps(rows, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
