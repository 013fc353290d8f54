"""Where to gate verification: for a config's matcher scores, the share of queries whose best
match reaches each threshold (what a verifier would be asked to check) and the share of the
right best matches (4 m, at least 50 frames back) that still reach it, on each drive at
strides 1 and 3. The chosen ``online.threshold`` is the highest that keeps ``--keep`` of the
right best matches on every drive and stride.

    python benchmarks/verification_gate.py --drive kitti05:11 --drive kitti08:21 \\
        --config demo.yaml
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
from verifier_criteria import parse_drive

THRESHOLDS = [-0.60, -0.55, -0.52, -0.50, -0.48, -0.46, -0.45, -0.44, -0.42, -0.40, -0.38]


def scored(config: str, block: dict[str, Any], strides: list[int]) -> list[dict[str, Any]]:
    """Each stride's best-match scores and whether each best match is right."""
    from seqlpd.assembly import assemble, build_block
    from seqlpd.config.loader import load_config
    from seqlpd.pipeline import Pipeline

    _, cfg = load_config(config)
    cfg["runtime"] = {"progress": False, "plots": False}
    cfg["verifier"] = None
    cfg["online"] = {**cfg.get("online", {}), "threshold": None}
    desc = Pipeline(assemble({**cfg, "dataset": block})).describe(build_block("dataset", block))
    out = []
    for stride in strides:
        cfg["dataset"] = {**block, "params": {**block["params"], "stride": stride}}
        pipe = Pipeline(assemble(cfg))
        ds = build_block("dataset", cfg["dataset"])
        res = pipe.run(ds, descriptors=desc[::stride])
        right = pipe.evaluate(ds, res.results, res.closures).correct
        assert right is not None, "the drive has poses, so every best match is scored"
        scores = np.array([r.score if r.best is not None else -np.inf for r in res.results])
        out.append({"stride": stride, "scores": scores, "right": right})
    return out


def main(argv: list[str] | None = None) -> None:
    """Print each drive's pass and keep shares per threshold, and the threshold chosen."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--drive", action="append", default=None, help="NAME:SEED (repeatable)")
    ap.add_argument("--config", default="demo.yaml")
    ap.add_argument("--keep", type=float, default=0.98,
                    help="share of the right best matches the chosen threshold keeps")
    ap.add_argument("--json", type=Path, default=None)
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    drives = args.drive or ["kitti05:11", "kitti08:21"]
    for d in drives:
        parse_drive(d)
    out = _common.prepare_output(args.json or _common.RESULTS / "verification_gate.json")
    if args.setup_only:
        return
    print(_common.machine(), flush=True)
    rows: list[dict[str, Any]] = []
    for spec in drives:
        for run in scored(args.config, parse_drive(spec), [1, 3]):
            s, ok = run["scores"], run["right"]
            for t in THRESHOLDS:
                rows.append({"drive": spec, "stride": run["stride"], "threshold": t,
                             "verified": float(np.mean(s >= t)),
                             "right_kept": float(np.mean(s[ok] >= t)) if ok.any() else 1.0})
    runs = sorted({(r["drive"], r["stride"]) for r in rows})
    print("threshold  " + "  ".join(f"{d} x{k}: verified / right kept" for d, k in runs))
    for t in THRESHOLDS:
        cells = [next(r for r in rows if (r["drive"], r["stride"], r["threshold"]) == (d, k, t))
                 for d, k in runs]
        print(f"{t:9.2f}  " + "  ".join(f"{c['verified']:.3f} / {c['right_kept']:.3f}"
                                       for c in cells))
    fit = [t for t in THRESHOLDS
           if all(r["right_kept"] >= args.keep for r in rows if r["threshold"] == t)]
    chosen = max(fit) if fit else None
    print(f"highest threshold keeping {args.keep:.0%} of the right best matches everywhere: "
          f"{chosen}")
    out.write_text(json.dumps({"config": args.config, "keep": args.keep, "chosen": chosen,
                               "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
