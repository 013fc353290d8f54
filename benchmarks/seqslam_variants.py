"""Loop-closure accuracy of SeqSLAM variants against the single-frame baseline on the demo drive.

Describes the built-in simulated drive once (M2DP, both PCA sign rules), then runs every
matcher variant on the same descriptors through the offline pipeline. Prints max F1,
recall at 100% precision and average precision per variant.

    python benchmarks/seqslam_variants.py
"""

from __future__ import annotations

import copy
import os
import sys
from pathlib import Path
from typing import Any

from seqlpd.config.loader import load_config
from seqlpd.pipeline import Pipeline

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common

VARIANTS: list[tuple[str, dict[str, Any], dict[str, Any]]] = [
    ("single frame, exhaustive", {"type": "single_frame"}, {"mode": "exhaustive"}),
    ("SeqSLAM OpenSeqSLAM defaults (ds 10, R 10)", {"type": "seqslam"}, {"mode": "exhaustive"}),
    ("SeqSLAM R 10, decision raw", {"type": "seqslam", "params": {"decision": "raw"}},
     {"mode": "exhaustive"}),
    ("SeqSLAM no contrast (R 0)", {"type": "seqslam", "params": {"contrast_window": 0}},
     {"mode": "exhaustive"}),
    ("SeqSLAM R 0, ds 5", {"type": "seqslam", "params": {"contrast_window": 0, "ds": 5}},
     {"mode": "exhaustive"}),
    ("SeqSLAM R 0, margin decision",
     {"type": "seqslam", "params": {"contrast_window": 0, "decision": "margin"}},
     {"mode": "exhaustive"}),
    ("SeqSLAM R 0, partial >= 3", {"type": "seqslam",
                                   "params": {"contrast_window": 0, "min_length": 3}},
     {"mode": "exhaustive"}),
    ("SeqSLAM R 0, partial >= 3, no reverse",
     {"type": "seqslam", "params": {"contrast_window": 0, "min_length": 3, "reverse": False}},
     {"mode": "exhaustive"}),
    ("SeqSLAM R 0, partial >= 3, coarse-to-fine top 2",
     {"type": "seqslam", "params": {"contrast_window": 0, "min_length": 3}},
     {"mode": "coarse_to_fine", "top_clusters": 2}),
]


def main(argv: list[str] | None = None) -> None:
    """Run every variant for both M2DP sign rules and print a Markdown table."""
    if _common.only_setup(__doc__, argv):
        return
    base = load_config("m2dp.yaml")[1]
    base["runtime"] = {"progress": False, "plots": False}
    dataset = Pipeline.from_config(base).open_dataset()
    print(f"demo drive: {len(dataset)} frames; machine: {os.cpu_count()} CPUs")
    print("| M2DP sign rule | matcher | max F1 | R@100%P | AP |")
    print("|---|---|---|---|---|")
    for sign_rule in ("matlab", "skew"):
        cfg = copy.deepcopy(base)
        cfg["descriptor"]["params"] = {"sign_rule": sign_rule}
        descriptors = Pipeline.from_config(cfg).describe(dataset)
        for label, matcher, search in VARIANTS:
            run_cfg = {**cfg, "matcher": matcher, "search": search}
            m = Pipeline.from_config(run_cfg).run(dataset, descriptors=descriptors).metrics
            print(f"| {sign_rule} | {label} | {m['max_f1']:.3f} | "
                  f"{m['recall_at_100_precision']:.3f} | {m['average_precision']:.3f} |")


if __name__ == "__main__":
    main()
