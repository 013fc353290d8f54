"""Same-place retrieval on real KITTI scans, for any descriptor a config names, turned by 0 and
by 180 degrees (a road driven the other way).

    python benchmarks/real_retrieval.py
    python benchmarks/real_retrieval.py --config m2dp.yaml --config demo.yaml
    python benchmarks/real_retrieval.py --descriptor '{"type": "m2dp", "params": {}}'

m2dp_yaw.py asks this of M2DP on 4096-point cuts; this script asks it of each descriptor as the
pipeline runs it. Each descriptor is built from a config's ``descriptor:`` block through the
registry (``seqlpd.assembly.build_block``, as ``assemble`` builds it): ``--config`` takes a
built-in config's block (or a YAML file's), ``--descriptor`` a block given inline. Defaults:
M2DP with the skew sign rule (m2dp.yaml) and with ``sign_rule: match`` (m2dp.yaml with that
one parameter changed), the shipped LPD-Light (seqlpd.yaml), PointNetVLAD as
configs/ablations/paper_table1.yaml runs it (``weights: auto``: untrained when no weights
ship, which the table says) and Scan Context (demo.yaml).

The 20 real scans in ../shared/data/kitti_scans (frames 0-9 of sequences 00 and 05) are read
with the project's KITTI reader and passed whole (about 120k points, x, y, z, reflectance) to
``describe``, one scan per call, as the online detector does: each descriptor prepares them
its own way (LPD-Light removes the ground and samples 512 points, PointNetVLAD samples
4096). The database holds the 20 unturned scans; each scan, turned about z by each ``--yaw``,
queries it. A query succeeds if its nearest entry, by the descriptor's own distance when it
has one (``DescriptorExtractor.has_own_distance``: Scan Context's column shift, M2DP's
``match`` rule) and by L2 otherwise, is the same scan or a neighbouring frame (|i - j| <= 1) of
the same sequence; "self out" leaves the query's own scan out of the database, so only a
neighbouring frame counts. Unturned queries are the database's own descriptors (each
descriptor is deterministic per cloud), so "yaw 0, self in" checks only that.

ms/scan is the median wall time of one ``describe([scan])`` over the 20 scans and their turned
copies, after one untimed call that loads any network. Torch threads are what the pipeline
leaves them at: a learned descriptor sets them on loading (its ``threads`` parameter, by default
every CPU); the others do not use torch. They are reset to the process's default before each
descriptor and reported per row. Medians on a shared machine scale with its load, printed.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common  # noqa: E402

SCANS = ROOT.parent / "shared" / "data" / "kitti_scans" / "sequences"

# (label, config source for seqlpd.config.loader.load_config); the descriptor block is taken
# from the loaded config. The PointNetVLAD block is the pointnetvlad axis of
# configs/ablations/paper_table1.yaml (no pipeline config names PointNetVLAD).
DEFAULTS: list[tuple[str, Any]] = [
    ("m2dp.yaml (skew)", "m2dp.yaml"),
    ("m2dp.yaml, sign_rule: match",
     {"extends": "m2dp.yaml", "descriptor": {"params": {"sign_rule": "match"}}}),
    ("seqlpd.yaml (LPD-Light)", "seqlpd.yaml"),
    ("pointnetvlad (paper_table1)",
     {"extends": "m2dp.yaml",
      "descriptor": {"type": "pointnetvlad", "params": {"weights": "auto", "num_points": 4096}}}),
    ("demo.yaml (Scan Context)", "demo.yaml"),
]


def load_scans() -> tuple[list[np.ndarray], list[tuple[str, int]]]:
    """Every scan whole, as the KITTI reader gives it, with (sequence, frame) labels."""
    from seqlpd.data.kitti import KittiOdometry

    clouds, labels = [], []
    for seq_dir in sorted(p for p in SCANS.iterdir() if (p / "velodyne").is_dir()):
        data = KittiOdometry(path=str(seq_dir), published_tr=True, partial=True)
        for i in range(len(data)):
            clouds.append(data[i].points)
            labels.append((seq_dir.name, int(data.lines[i])))
    return clouds, labels


def nearest(dist: np.ndarray, *, exclude_self: bool) -> np.ndarray:
    """Index of each query's nearest database entry (query i is database entry i)."""
    d = np.array(dist, dtype=np.float64, copy=True)
    if exclude_self:
        np.fill_diagonal(d, np.inf)
    return np.argmin(d, axis=1)


def success_rate(best: np.ndarray, labels: list[tuple[str, int]]) -> float:
    """Fraction of queries whose nearest entry is the same scan or a neighbouring frame."""
    hits = 0
    for i, j in enumerate(best):
        (seq_q, f_q), (seq_d, f_d) = labels[i], labels[int(j)]
        hits += seq_q == seq_d and abs(f_q - f_d) <= 1
    return hits / len(labels)


def build(source: Any) -> tuple[Any, dict[str, Any]]:
    """The descriptor of a config source (built-in name, path, mapping, or ``{"block": ...}``
    for an inline descriptor block) and the block it was built from."""
    from seqlpd.assembly import build_block
    from seqlpd.config.loader import load_config

    if isinstance(source, dict) and "block" in source:
        block = source["block"]
    else:
        cfg, _ = load_config(source)
        block = cfg.descriptor.model_dump(mode="json")
    return build_block("descriptor", block), block


def run_one(label: str, source: Any, clouds: list[np.ndarray], labels: list[tuple[str, int]],
            yaws: list[float], default_threads: int) -> dict[str, Any]:
    """One descriptor's success rates per yaw, with and without the query's own scan."""
    import torch

    from seqlpd.assembly import component_block
    from seqlpd.testing.synthetic import rotate_yaw

    torch.set_num_threads(default_threads)
    row: dict[str, Any] = {"label": label}
    try:
        descriptor, block = build(source)
        row["block"] = block
        descriptor.describe([clouds[0]])  # untimed: loads a network, warms caches
        times: list[float] = []

        def describe_all(scans: list[np.ndarray]) -> np.ndarray:
            out = []
            for cloud in scans:
                t0 = time.perf_counter()
                out.append(descriptor.describe([cloud])[0])
                times.append(time.perf_counter() - t0)
            return np.stack(out)

        database = describe_all(clouds)
        row.update(resolved=component_block(descriptor),
                   checkpoint=descriptor.checkpoint_identity(),
                   distance="own" if descriptor.has_own_distance else "L2",
                   dim=int(descriptor.dim),
                   torch_threads=torch.get_num_threads() if hasattr(type(descriptor), "model")
                   else None)  # only the learned descriptors run torch
        if hasattr(descriptor, "input_points"):
            row["input_points"] = int(descriptor.input_points)
        per_yaw = {}
        for yaw in yaws:
            queries = database if yaw % 360 == 0 else describe_all(
                [rotate_yaw(c, yaw) for c in clouds])
            dist = descriptor.distance(queries, database)
            entry = {}
            for key, exclude in (("self_in", False), ("self_out", True)):
                best = nearest(dist, exclude_self=exclude)
                entry[key] = success_rate(best, labels)
                entry[f"{key}_nearest"] = [list(labels[int(j)]) for j in best]
            per_yaw[f"{yaw:g}"] = entry
        row["yaw"] = per_yaw
        row["describe_ms_median"] = 1000.0 * float(np.median(times))
        row["describe_calls"] = len(times)
    except Exception as exc:  # a descriptor that fails on raw scans is a finding, not a crash
        row["error"] = f"{type(exc).__name__}: {exc}"
    return row


def sources(args: argparse.Namespace) -> list[tuple[str, Any]]:
    """The descriptors asked for: --config and --descriptor in order, else the defaults."""
    if not (args.config or args.descriptor):
        return list(DEFAULTS)
    out: list[tuple[str, Any]] = [(c, c) for c in args.config or []]
    for text in args.descriptor or []:
        try:
            block = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"--descriptor {text!r}: not JSON: {exc}") from exc
        if not isinstance(block, dict) or "type" not in block:
            raise SystemExit(f"--descriptor {text!r}: expected a block "
                             '{"type": NAME, "params": {...}}')
        out.append((json.dumps(block, separators=(",", ":")), {"block": block}))
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the table and write the JSON; 2 if the scans are missing."""
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--config", action="append", metavar="NAME.yaml",
                    help="a built-in config (or YAML path) whose descriptor block to run; "
                    "repeatable")
    ap.add_argument("--descriptor", action="append", metavar="JSON",
                    help='an inline descriptor block, {"type": ..., "params": {...}}; '
                    "repeatable")
    ap.add_argument("--yaw", type=float, nargs="+", default=[0.0, 180.0],
                    help="query turns about z, in degrees (default: 0 180)")
    ap.add_argument("--json", type=Path, default=None,
                    help="where to write the results (default: "
                    "benchmarks/results/real_retrieval.json)")
    _common.add_setup_only(ap)
    args = ap.parse_args(argv)
    args.json = _common.prepare_output(args.json or _common.RESULTS / "real_retrieval.json")
    todo = sources(args)
    if args.setup_only:
        return 0
    if not SCANS.exists():
        print(f"real KITTI scans not found at {SCANS}", file=sys.stderr)
        return 2
    import torch

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    default_threads = torch.get_num_threads()
    clouds, labels = load_scans()
    load_start = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, torch {torch.__version__} (default threads "
          f"{default_threads}), numpy {np.__version__}, load average {load_start}")
    print(f"{len(clouds)} real KITTI scans ({', '.join(sorted({s for s, _ in labels}))}), "
          f"{int(np.median([len(c) for c in clouds]))} points median, passed whole to "
          f"describe; success = nearest is the same scan or a neighbouring frame (|i-j| <= 1)")
    rows = []
    for label, source in todo:
        rows.append(run_one(label, source, clouds, labels, args.yaw, default_threads))
        if "error" in rows[-1]:
            print(f"{label}: FAILED: {rows[-1]['error']}", flush=True)

    cols = [f"yaw {y:g} self {k}" for y in args.yaw for k in ("in", "out")]
    width = max(len(r["label"]) for r in rows)
    print()
    print(f"{'descriptor':<{width}}  {'dist':>4} " + " ".join(f"{c:>16}" for c in cols)
          + f" {'ms/scan':>8} {'torch':>7}")
    for r in rows:
        if "error" in r:
            print(f"{r['label']:<{width}}  failed: {r['error']}")
            continue
        cells = [r["yaw"][f"{y:g}"][f"self_{k}"] for y in args.yaw for k in ("in", "out")]
        print(f"{r['label']:<{width}}  {r['distance']:>4} "
              + " ".join(f"{c:>16.0%}" for c in cells)
              + f" {r['describe_ms_median']:>8.1f} {r['torch_threads'] or '-':>7}")
    for r in rows:
        ck = r.get("checkpoint")
        if ck is not None and not ck.get("trained", True):
            print(f"note: {r['label']} runs UNTRAINED (no shipped weights; seed {ck['seed']})")
    load_end = os.getloadavg()
    print(f"ms/scan: median of {rows[0].get('describe_calls', '?')} describe([scan]) calls "
          f"per descriptor; torch: its threads ('-': no torch); load average at the end {load_end}")
    args.json.write_text(json.dumps({
        "machine": {"cpus": os.cpu_count(), "torch": torch.__version__,
                    "torch_default_threads": default_threads,
                    "load_average_start": load_start, "load_average_end": load_end},
        "scans": [list(x) for x in labels],
        "points": [len(c) for c in clouds],
        "yaws": args.yaw,
        "rows": rows,
    }, indent=2, default=float) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
