"""Running a sweep: extract each (dataset, descriptor) pair once, cluster each (descriptors,
clusterer) pair once, then run every pipeline on the cached stages, then report.

Layout of the output folder::

    OUT/cache/{descriptors,clusters}/..   content-addressed stage cache (shareable)
    OUT/runs/<run>/record.json            written last: its presence means the run finished
    OUT/runs/<run>/<run>/<stamp>/         the pipeline's own run folder
    OUT/report.html, table.md, table.csv, results.json
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seqlpd.ablation.cache import StageCache, cluster_key, descriptor_key
from seqlpd.ablation.engines import LocalEngine, RayEngine
from seqlpd.ablation.stages import cluster_job, describe_job, run_job
from seqlpd.ablation.sweep import RunSpec, Sweep

logger = logging.getLogger(__name__)


@dataclass
class SweepOutcome:
    """What a sweep did: the records of every run and the stage counters."""

    records: list[dict[str, Any]]
    counters: dict[str, int]
    executed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    seconds: float = 0.0


def stage_keys(run: RunSpec) -> tuple[str, str | None]:
    """The cache keys of a run's descriptors and (when it clusters) clustering."""
    from seqlpd.assembly import search_policy
    from seqlpd.config.schema import PipelineConfig

    cfg = run.config
    dk = descriptor_key(cfg["dataset"], cfg["descriptor"])
    clusters = search_policy(PipelineConfig.model_validate(cfg)).coarse_to_fine
    return dk, (cluster_key(dk, cfg["clusterer"]) if clusters else None)


def finished(runs_dir: Path, run: RunSpec) -> dict[str, Any] | None:
    """The record of a run that finished with this very config, else None."""
    p = runs_dir / run.name / "record.json"
    if not p.is_file():
        return None
    try:
        rec: dict[str, Any] = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return rec if rec.get("status") == "ok" and rec.get("config_hash") == run.config_hash \
        else None


def run_sweep(sweep: Sweep, out: Path, engine: LocalEngine | RayEngine, *,
              resume: bool = False) -> SweepOutcome:
    """Execute the sweep's runs (all, or with ``resume`` those not finished) on ``engine``."""
    t_start = time.perf_counter()
    out = Path(out)
    cache_root, runs_dir = out / "cache", out / "runs"
    cache = StageCache(cache_root)
    done: dict[str, dict[str, Any]] = {}
    if resume:
        for r in sweep.runs:
            rec = finished(runs_dir, r)
            if rec is not None:
                done[r.name] = rec
        logger.info("resume: %d of %d runs already finished", len(done), len(sweep.runs))
    todo = [r for r in sweep.runs if r.name not in done]
    keys = {r.name: stage_keys(r) for r in sweep.runs}
    counters = {"runs": len(sweep.runs), "runs_skipped": len(done), "runs_executed": len(todo),
                "descriptor_pairs": len({k[0] for k in keys.values()}),
                "clustering_pairs": len({k[1] for k in keys.values() if k[1]})}

    desc_jobs: dict[str, RunSpec] = {}
    for r in todo:
        dk = keys[r.name][0]
        if dk not in desc_jobs and not cache.has("descriptors", dk):
            desc_jobs[dk] = r
    stage_errors: dict[str, str] = {}
    _warm_datasets(desc_jobs, stage_errors)
    counters["descriptor_extractions"] = _describe_all(engine, cache_root, desc_jobs,
                                                       stage_errors)
    counters["descriptor_cache_hits"] = len({keys[r.name][0] for r in todo}) - len(desc_jobs)

    clus_jobs: dict[str, tuple[str, dict[str, Any]]] = {}
    for r in todo:
        dk, ck = keys[r.name]
        if ck and ck not in clus_jobs and dk not in stage_errors and not cache.has("clusters", ck):
            clus_jobs[ck] = (dk, r.config["clusterer"])
    ck_list = list(clus_jobs)
    n_clustered = 0
    for i, res, cerr in engine.map(cluster_job, [(str(cache_root), k, *clus_jobs[k])
                                                 for k in ck_list]):
        if cerr is not None:
            stage_errors[ck_list[i]] = f"clustering failed: {type(cerr).__name__}: {cerr}"
        elif res["computed"]:
            n_clustered += 1
    counters["clusterings"] = n_clustered

    records = dict(done)
    args, names = [], []
    for r in todo:
        dk, ck = keys[r.name]
        why = stage_errors.get(dk) or (stage_errors.get(ck) if ck else None)
        if why:
            records[r.name] = _failed(runs_dir, r, why)
            continue
        args.append((str(cache_root), str(runs_dir), r.name, r.config, dk, ck, r.config_hash))
        names.append(r.name)
    for i, rec, err in engine.map(run_job, args):
        if err is not None:  # the worker itself died (run_job records ordinary errors)
            rec = _failed(runs_dir, next(r for r in todo if r.name == names[i]),
                          f"worker died: {type(err).__name__}: {err}")
        records[rec["name"]] = rec
        logger.info("run %s: %s", rec["name"], rec["status"])
    for name in records:
        records[name]["resumed"] = name in done
    ordered = [records[r.name] for r in sweep.runs]
    return SweepOutcome(ordered, counters, [r.name for r in todo], list(done),
                        time.perf_counter() - t_start)


def _describe_all(engine: LocalEngine | RayEngine, cache_root: Path,
                  jobs: dict[str, RunSpec], errors: dict[str, str]) -> int:
    """Run the descriptor extractions; return how many were computed."""
    keys = list(jobs)
    computed = 0
    small = []
    for k in keys:
        if k in errors:
            continue
        cfg = jobs[k].config
        if isinstance(engine, RayEngine):
            n = _frames(cfg["dataset"])
            if n >= engine.data_min_frames:
                try:
                    engine.describe_dataset(str(cache_root), k, cfg["dataset"],
                                            cfg["descriptor"], cfg["runtime"]["batch_size"], n)
                    computed += 1
                except Exception as exc:  # noqa: BLE001 - recorded for the dependent runs
                    errors[k] = f"descriptor extraction failed: {type(exc).__name__}: {exc}"
                continue
        small.append(k)
    args = [(str(cache_root), k, jobs[k].config["dataset"], jobs[k].config["descriptor"],
             jobs[k].config["runtime"]["batch_size"]) for k in small]
    for i, res, derr in engine.map(describe_job, args):
        if derr is not None:
            errors[small[i]] = f"descriptor extraction failed: {type(derr).__name__}: {derr}"
            logger.error("%s", errors[small[i]])
        elif res["computed"]:
            computed += 1
    return computed


def _warm_datasets(jobs: dict[str, RunSpec], errors: dict[str, str]) -> None:
    """Open each dataset once here first, so a dataset built on first use (a simulated
    drive) is built once, not by every worker that extracts descriptors from it."""
    from seqlpd.ablation.stages import open_dataset_block
    from seqlpd.ablation.sweep import stable_hash

    opened: dict[str, str | None] = {}
    for k, run in jobs.items():
        block = run.config["dataset"]
        h = stable_hash(block)
        if h not in opened:
            try:
                open_dataset_block(block)
                opened[h] = None
            except Exception as exc:  # noqa: BLE001 - recorded for the dependent runs
                opened[h] = f"dataset failed to open: {type(exc).__name__}: {exc}"
                logger.error("%s: %s", run.dataset, opened[h])
        if opened[h]:
            errors[k] = str(opened[h])


def _frames(block: dict[str, Any]) -> int:
    from seqlpd.ablation.stages import open_dataset_block

    return len(open_dataset_block(block))


def _failed(runs_dir: Path, run: RunSpec, error: str) -> dict[str, Any]:
    from seqlpd.ablation.cache import atomic_write_text

    rec = {"name": run.name, "status": "failed", "error": error,
           "config_hash": run.config_hash, "seconds": 0.0}
    atomic_write_text(runs_dir / run.name / "record.json", json.dumps(rec, indent=2) + "\n")
    return rec
