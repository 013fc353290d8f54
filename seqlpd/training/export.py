"""Ship a trained checkpoint: fp16 weights under ``seqlpd/assets/weights`` plus a manifest entry.

The entry records the file's sha256, the training config, the data seeds, the measured
metrics (the training history and the held-out comparison with the untrained network) and
a statement of the recipe. A checkpoint is shipped only when it beats the untrained network
on held-out worlds by ``MIN_GAIN`` points of Recall@1; otherwise :func:`ship_weights`
refuses.

    python -m seqlpd.training.export CHECKPOINT NAME --table TABLE_JSON --recipe TEXT
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any

from seqlpd.errors import DataError

logger = logging.getLogger(__name__)

#: the largest file the package should carry (the issue's "about 40 MB")
MAX_BYTES = 42_000_000
#: percentage points of held-out Recall@1 over the untrained network needed to ship
MIN_GAIN = 5.0


def ship_weights(checkpoint: str | os.PathLike[str], name: str, held_out: dict[str, Any],
                 recipe: str, weights_dir: Path | None = None,
                 min_gain: float = MIN_GAIN) -> dict[str, Any]:
    """Write ``NAME.pt`` (fp16) and its manifest entry; returns the entry.

    ``held_out`` holds ``trained`` and ``untrained`` metric dicts (``recall@1`` at least)
    measured on worlds no training run used, plus their ``seeds``. "Clearly better" means
    a held-out Recall@1 at least ``min_gain`` percentage points above the untrained one.
    """
    from seqlpd.descriptors.learned import MANIFEST, WEIGHTS_DIR
    from seqlpd.nn.checkpoint import load_checkpoint, save_checkpoint

    out_dir = weights_dir or WEIGHTS_DIR
    manifest = out_dir / MANIFEST.name
    trained, untrained = held_out["trained"], held_out["untrained"]
    gain = trained["recall@1"] - untrained["recall@1"]
    if not gain >= min_gain:
        raise DataError(f"{checkpoint}: held-out Recall@1 {trained['recall@1']:.1f} does not "
                        f"beat the untrained network's {untrained['recall@1']:.1f} by "
                        f"{min_gain:g} points; not shipped")
    ck = load_checkpoint(checkpoint, architecture=name)
    data = ck.config.get("data", {})
    overlap = set(held_out.get("seeds", [])) & set(data.get("train_seeds", []))
    if overlap:
        raise DataError(f"held-out seeds {sorted(overlap)} were used in training")
    path = save_checkpoint(out_dir / f"{name}.pt", ck.model(), name, ck.arch_params,
                           config=ck.config, metrics=ck.metrics, half=True)
    size = path.stat().st_size
    if size > MAX_BYTES:
        path.unlink()
        raise DataError(f"{path}: {size / 1e6:.1f} MB is over the {MAX_BYTES / 1e6:.0f} MB limit")
    entry = {
        "file": path.name,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "bytes": size,
        "dtype": "float16",
        "architecture": name,
        "arch_params": ck.arch_params,
        "recipe": recipe,
        "training_config": ck.config,
        "data_seeds": {"train": data.get("train_seeds"), "validation": data.get("val_seeds"),
                       "held_out": held_out.get("seeds")},
        "metrics": {"training": ck.metrics, "held_out": held_out},
    }
    models = {}
    if manifest.is_file():
        models = dict(json.loads(manifest.read_text()).get("models", {}))
    models[name] = entry
    tmp = manifest.with_name(manifest.name + ".tmp")
    tmp.write_text(json.dumps({"models": models}, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, manifest)
    logger.info("shipped %s (%.1f MB) to %s", name, size / 1e6, path)
    return entry


def main() -> None:
    """``python -m seqlpd.training.export CHECKPOINT NAME --table T.json --recipe TEXT``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("name", help="architecture (also the shipped name)")
    ap.add_argument("--table", type=Path, required=True,
                    help="JSON written by benchmarks/table1.py --json")
    ap.add_argument("--label", required=True, help="the trained row's label in the table")
    ap.add_argument("--recipe", required=True)
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO)
    t = json.loads(args.table.read_text())
    res = t["results"]
    held = {"seeds": t["seeds"], "protocol": t.get("protocol", ""),
            "trained": res[args.label], "untrained": res[f"{args.label} (untrained)"],
            "m2dp": {k: v for k, v in res.items() if k.startswith("M2DP")}}
    entry = ship_weights(args.checkpoint, args.name, held, args.recipe)
    logger.info("%s sha256 %s", entry["file"], entry["sha256"])


if __name__ == "__main__":
    main()
