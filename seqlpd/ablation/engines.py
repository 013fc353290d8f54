"""Where sweep jobs run: a local process pool (default) or a Ray cluster.

An engine maps a job function over argument tuples and yields ``(index, result, error)`` as
jobs finish. Ray is imported only by :class:`RayEngine`; it is the optional extra ``ray``.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.errors import ConfigError

logger = logging.getLogger(__name__)

Outcome = tuple[int, Any, BaseException | None]


def _limit_threads(threads: int) -> None:
    # Each worker gets its share of the cores; without this every worker's BLAS and torch
    # would start one thread per core and the pool would oversubscribe the machine.
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)


class LocalEngine:
    """A process pool sized to the cores (``workers=1`` runs jobs in this process)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[Outcome]:
        """Run ``fn(*a)`` for each ``a``; yield outcomes as they finish."""
        if self.workers == 1 or len(args) <= 1:
            for i, a in enumerate(args):
                try:
                    yield i, fn(*a), None
                except Exception as exc:  # noqa: BLE001 - handed to the caller to record
                    yield i, None, exc
            return
        n = min(self.workers, len(args))
        threads = max(1, (os.cpu_count() or 1) // n)
        ctx = multiprocessing.get_context("spawn")  # fresh interpreters, as on a cluster
        with ProcessPoolExecutor(n, mp_context=ctx, initializer=_limit_threads,
                                 initargs=(threads,)) as pool:
            futures: dict[Future[Any], int] = {pool.submit(fn, *a): i for i, a in enumerate(args)}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    err = f.exception()
                    yield futures[f], (None if err else f.result()), err

    def close(self) -> None:
        """Nothing to release."""


class RayEngine:
    """Jobs as Ray tasks; large descriptor extractions as Ray Data ``map_batches`` over an
    actor pool (one model load per actor, a GPU per actor when the cluster has GPUs)."""

    name = "ray"

    def __init__(self, address: str | None = None, *, data_min_frames: int = 2000,
                 actors: int | None = None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ConfigError("--engine ray needs Ray: pip install 'seqlpd[ray]' (or "
                              "pip install 'ray[data]')", key="engine") from exc
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        elif address:
            logger.warning("Ray is already initialised; --address %s is ignored", address)
        self.data_min_frames = data_min_frames
        self.actors = actors

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[Outcome]:
        """Run ``fn(*a)`` as one Ray task per argument tuple."""
        remote = self.ray.remote(num_cpus=1)(fn)
        refs = {remote.remote(*a): i for i, a in enumerate(args)}
        pending = list(refs)
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    yield refs[ref], self.ray.get(ref), None
                except Exception as exc:  # noqa: BLE001 - a failed task is recorded
                    yield refs[ref], None, _unwrap(exc)

    def gpus(self) -> float:
        """GPUs the cluster offers."""
        return float(self.ray.cluster_resources().get("GPU", 0.0))

    def describe_dataset(self, cache_root: str, key: str, dataset: dict[str, Any],
                         descriptor: dict[str, Any], batch_size: int, n_frames: int
                         ) -> dict[str, Any]:
        """Extract one dataset's descriptors with Ray Data and cache them."""
        import time

        from seqlpd.ablation.cache import StageCache
        from seqlpd.ablation.stages import open_dataset_block, store_descriptors

        cpus = int(self.ray.cluster_resources().get("CPU", 1))
        gpus = self.gpus()
        # on CPU, one core stays free for Ray Data's read tasks, or the pool would starve them
        n_actors = self.actors or max(1, int(gpus) if gpus >= 1 else cpus - 1)
        t0 = time.perf_counter()
        ds = self.ray.data.range(n_frames, override_num_blocks=max(n_actors * 2, 1))
        out = ds.map_batches(DescribeActor, batch_size=batch_size, concurrency=n_actors,
                             num_gpus=1 if gpus >= 1 else 0, num_cpus=0 if gpus >= 1 else 1,
                             fn_constructor_kwargs={"dataset": dataset,
                                                    "descriptor": descriptor},
                             batch_format="numpy")
        ids: list[np.ndarray] = []
        descs: list[np.ndarray] = []
        for batch in out.iter_batches(batch_size=None, batch_format="numpy"):
            ids.append(batch["id"])
            descs.append(batch["descriptor"])
        seconds = time.perf_counter() - t0
        order = np.argsort(np.concatenate(ids))
        desc = np.concatenate(descs)[order].astype(np.float32)
        if len(desc) != n_frames:
            raise RuntimeError(f"Ray Data returned {len(desc)} descriptors for {n_frames} frames")
        logger.info("Ray Data extraction with %d actor(s), %s", n_actors,
                    "GPU" if gpus >= 1 else "CPU")
        return store_descriptors(StageCache(Path(cache_root)), key, open_dataset_block(dataset),
                                 desc,                                 descriptor, seconds, 0.0)

    def close(self) -> None:
        """Leave Ray running when the caller started it; shut down what we started."""


class DescribeActor:
    """A Ray Data callable class: opens the dataset and loads the model once per actor."""

    def __init__(self, dataset: dict[str, Any], descriptor: dict[str, Any]) -> None:
        from seqlpd.ablation.stages import open_dataset_block
        from seqlpd.assembly import build_block

        self.dataset = open_dataset_block(dataset)
        self.extractor = build_block("descriptor", descriptor)

    def __call__(self, batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Descriptors of the frames whose indices are in ``batch['id']``."""
        ids = np.asarray(batch["id"], np.int64)
        desc = self.extractor.describe([self.dataset[int(i)].points for i in ids])
        return {"id": ids, "descriptor": np.asarray(desc, np.float32)}


def _unwrap(exc: BaseException) -> BaseException:
    """The user's exception inside a RayTaskError, when Ray kept it."""
    cause = getattr(exc, "cause", None)
    return cause if isinstance(cause, BaseException) else exc


def make_engine(name: str, *, address: str | None = None, workers: int | None = None
                ) -> LocalEngine | RayEngine:
    """The engine ``--engine`` names."""
    if name == "local":
        if address:
            raise ConfigError("--address only applies to --engine ray", key="address")
        return LocalEngine(workers)
    if name == "ray":
        return RayEngine(address)
    raise ConfigError(f"unknown engine {name!r}; available: local, ray", key="engine")
