"""A configured pipeline and its offline run.

:meth:`Pipeline.run` reads as the table of contents of a run: describe every frame, build the
map index, match every frame against the frames before it, evaluate, write. Offline runs
cluster the whole map once before matching; the online detector (``seqlpd.LoopDetector``),
its peer over the same :class:`~seqlpd.assembly.Assembly`, maintains clusters incrementally.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.assembly import Assembly, ConfigSource, assemble
from seqlpd.config.schema import PipelineConfig
from seqlpd.core.dataset import Dataset
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.matcher import Matcher
from seqlpd.core.recent import travelled_distance
from seqlpd.errors import ConfigError, DataError, InputError
from seqlpd.matching.nearest import coarse_key
from seqlpd.pipeline import plots
from seqlpd.pipeline.evaluation import Evaluation, make_evaluator
from seqlpd.pipeline.search import make_search
from seqlpd.pipeline.timing import StageTimer
from seqlpd.pipeline.verify import make_verification
from seqlpd.run_folder import RunFolder, check_results_root
from seqlpd.types import Closure, ClusterResult, MatchResult

logger = logging.getLogger(__name__)


@dataclass
class RunResult:
    """What a run produced."""

    folder: Path | None
    metrics: dict[str, Any]
    descriptors: np.ndarray
    results: list[MatchResult]
    closures: list[Closure]
    """The accepted closures: verified ones carry a relative pose and fitness."""


class Pipeline:
    """Descriptor, optional clusterer and matcher of an :class:`Assembly`, run offline."""

    def __init__(self, assembly: Assembly) -> None:
        if assembly.config is None or assembly.resolved is None:
            raise ValueError("an offline Pipeline needs an assembly made from a config "
                             "(seqlpd.assembly.assemble)")
        self.assembly = assembly
        self.cfg: PipelineConfig = assembly.config
        self.resolved: dict[str, Any] = assembly.resolved
        self.descriptor: DescriptorExtractor[Any] = assembly.descriptor
        self.clusterer = assembly.clusterer
        self.matcher: Matcher[Any] = assembly.matcher
        self.search = make_search(assembly.search, assembly.clusterer,
                                  coarse_key(assembly.descriptor))
        self.verification = make_verification(assembly.verifier, assembly.descriptor,
                                              assembly.online)
        self.timer = StageTimer()
        self._travelled_of: tuple[Dataset[Any] | None, np.ndarray | None] | None = None

    @classmethod
    def from_config(cls, source: ConfigSource) -> Pipeline:
        """Load, validate and build a pipeline from a YAML path, built-in name or mapping."""
        return cls(assemble(source))

    def open_dataset(self, data: str | Path | None = None) -> Dataset[Any]:
        """The dataset given on the command line, else the config's ``dataset`` block."""
        return self.assembly.open_dataset(data)

    def run(self, dataset: Dataset[Any] | None = None, out: Path | None = None,
            descriptors: np.ndarray | None = None,
            clusters: ClusterResult | None = None) -> RunResult:
        """Describe, index, match, evaluate and (with ``out``) write one run.

        ``descriptors`` and ``clusters`` computed earlier (e.g. cached by an ablation) skip
        those stages."""
        if out is not None:
            check_results_root(out)  # before the work, not after it
        dataset = dataset if dataset is not None else self.open_dataset()
        if not self.matcher.needs_travelled and self.matcher.window > len(dataset):
            raise ConfigError(f"the matcher's sequence window ({self.matcher.window} frames) is "
                              f"longer than the dataset ({len(dataset)} frames); shorten "
                              f"matcher.params.ds", key="matcher.params.ds")
        if descriptors is None:
            descriptors = self.describe(dataset)
        self.build_index(descriptors, clusters, dataset)
        results = self.match_all(descriptors, dataset)
        results, closures = self.verification.apply(dataset, descriptors, results, self.timer)
        evaluation = self.evaluate(dataset, results, closures)
        folder = self.write(out, dataset, descriptors, results, evaluation,
                            closures) if out else None
        return RunResult(folder, evaluation.metrics, descriptors, results, closures)

    def describe(self, dataset: Dataset[Any]) -> np.ndarray:
        """Descriptors of every frame, ``(N, D)``, computed in batches with a progress bar."""
        from tqdm import tqdm

        n, bs = len(dataset), self.cfg.runtime.batch_size
        if n == 0:
            raise DataError(f"dataset {dataset!r} has no frames")
        given = self.descriptor.from_dataset(dataset)
        if given is not None:
            self.timer.add("describe", 0.0, n)
            return given
        out = np.empty((n, self.descriptor.dim), dtype=np.float32)
        bar = tqdm(total=n, desc=f"describe ({self.descriptor.name})", unit="frame",
                   disable=not self.cfg.runtime.progress, leave=False)
        for start in range(0, n, bs):
            frames = [_read_frame(dataset, i) for i in range(start, min(n, start + bs))]
            with self.timer.stage("describe_batch"):
                try:
                    out[start:start + len(frames)] = self.descriptor.describe(
                        [f.points for f in frames])
                except InputError:
                    self._name_bad_frame(dataset, start, frames)
                    raise
            bar.update(len(frames))
        bar.close()
        per_batch = self.timer.samples.pop("describe_batch")
        self.timer.add("describe", float(np.sum(per_batch)), n)
        return out

    def _name_bad_frame(self, dataset: Dataset[Any], start: int, frames: list[Any]) -> None:
        """Describe a failed batch's frames one by one; raise naming the first that fails."""
        for i, f in enumerate(frames, start=start):
            try:
                self.descriptor.describe([f.points])
            except InputError as exc:
                files = getattr(dataset, "files", None)
                where = f" ({files[i]})" if isinstance(files, list) else ""
                raise InputError(f"frame {i}{where}: {exc}") from exc

    def build_index(self, descriptors: np.ndarray, clusters: ClusterResult | None = None,
                    dataset: Dataset[Any] | None = None) -> None:
        """Cluster the map (when coarse-to-fine; ``clusters`` reuses a clustering of these
        descriptors) and index it for the matcher."""
        with self.timer.stage("cluster"):
            self.search.build(descriptors, clusters)
        with self.timer.stage("index"):
            self.matcher.fit(descriptors, travelled=self.matcher_travelled(dataset))

    def match_all(self, descriptors: np.ndarray, dataset: Dataset[Any] | None = None
                  ) -> list[MatchResult]:
        """Match each frame against the frames the recent-frame policy allows before it
        (its seconds and metres rules read the dataset's timestamps and poses)."""
        from tqdm import tqdm

        w, n = self.matcher.window, len(descriptors)
        k = self.verification.candidates_per_query
        limits = self.recent_limits(n, dataset)
        travelled = self.matcher_travelled(dataset)
        results = []
        for i in tqdm(range(n), desc=f"match ({self.matcher.name})", unit="frame",
                      disable=not self.cfg.runtime.progress, leave=False):
            with self.timer.stage("coarse"):
                cand = self.search.candidates(descriptors[i], int(limits[i]))
            with self.timer.stage("fine"):
                lo = max(0, i - w + 1)
                results.append(self.matcher.match(
                    descriptors[lo:i + 1], query_index=i, candidates=cand, k=k,
                    limit=int(limits[i]),
                    query_travelled=None if travelled is None else travelled[lo:i + 1]))
        return results

    def travelled(self, dataset: Dataset[Any] | None) -> np.ndarray | None:
        """Metres travelled up to each frame, from the dataset's poses (or positions);
        None without them. Computed once per dataset: indexing, the recent-frame rule and
        the matcher all read it."""
        if self._travelled_of is None or self._travelled_of[0] is not dataset:
            positions = None if dataset is None else dataset.positions
            self._travelled_of = (dataset, None if positions is None
                                  else travelled_distance(np.asarray(positions)))
        return self._travelled_of[1]

    def matcher_travelled(self, dataset: Dataset[Any] | None) -> np.ndarray | None:
        """What the matcher needs of :meth:`travelled` (None when it counts frames)."""
        if not self.matcher.needs_travelled:
            return None
        travelled = self.travelled(dataset)
        if travelled is None:
            raise InputError(f"matcher '{self.matcher.name}' measures sequences in metres "
                             f"(spacing), so the dataset needs poses; this one has none")
        return travelled

    def recent_limits(self, n: int, dataset: Dataset[Any] | None) -> np.ndarray:
        """For each of ``n`` frames, how many leading frames it may match."""
        policy = self.assembly.recent
        times = travelled = None
        if policy.needs_timestamps:
            times = None if dataset is None else dataset.timestamps
        if policy.needs_travelled:
            travelled = self.travelled(dataset)
        return np.array([policy.limit(i, n, timestamps=times, travelled=travelled,
                                      query_time=None if times is None else float(times[i]),
                                      query_travelled=None if travelled is None
                                      else float(travelled[i]))
                         for i in range(n)], dtype=np.int64)

    def evaluate(self, dataset: Dataset[Any], results: list[MatchResult],
                 closures: list[Closure] | None = None) -> Evaluation:
        """Precision-recall against pose ground truth (and the verified poses' precision),
        plus per-stage timing."""
        queries, matches, scores = _arrays(results)
        evaluation = make_evaluator(dataset, self.cfg.evaluation).evaluate(
            queries, matches, scores, closures or [])
        evaluation.metrics["timing_ms"] = self.timer.summary()
        evaluation.metrics["sequence_units"] = "metres" if self.matcher.needs_travelled \
            else "frames"
        info = self.search.clusters
        if info is not None:
            evaluation.metrics["clusters"] = {"k": info.n_clusters, **_plain(info.info)}
        return evaluation

    def write(self, out: Path, dataset: Dataset[Any], descriptors: np.ndarray,
              results: list[MatchResult], ev: Evaluation,
              closures: list[Closure] | None = None) -> Path:
        """Write metrics, closures, curve, config and plots; publish the folder."""
        folder = RunFolder(out, self.cfg.name)
        try:
            queries, matches, scores = _arrays(results)
            thr = ev.metrics.get("threshold_at_max_f1", np.inf)
            reverse = [int(r.best.reverse) if r.best else 0 for r in results]
            correct = ev.correct if ev.correct is not None else np.zeros(len(results), bool)
            folder.write_yaml("config.yaml", self.resolved)
            folder.write_json("metrics.json", ev.metrics)
            folder.write_csv("closures.csv", ["query", "match", "score", "accepted", "reverse",
                                              "correct"],
                             ((q, m, f"{s:.6g}", int(m >= 0 and s >= thr), rv, int(c))
                              for q, m, s, rv, c in zip(queries, matches, scores, reverse,
                                                        correct, strict=True)))
            if any(c.relative_pose is not None for c in closures or []):
                from seqlpd.export import write_closures_csv

                write_closures_csv(folder.path / "verified_closures.csv", closures or [])
            if ev.curve is not None:
                folder.write_csv("pr_curve.csv", ["threshold", "precision", "recall"],
                                 zip(ev.curve.threshold, ev.curve.precision, ev.curve.recall,
                                     strict=True))
            if self.cfg.runtime.plots:
                self._plots(folder.path, dataset, descriptors, queries, matches, scores, ev, thr)
                self._pose_plot(folder.path, dataset, closures or [])
            return folder.finish()
        except BaseException:
            folder.abandon()
            raise

    def _pose_plot(self, path: Path, dataset: Dataset[Any], closures: list[Closure]) -> None:
        verified = [c for c in closures if c.relative_pose is not None]
        if not verified or dataset.poses is None:
            return
        from seqlpd.eval.poses import pose_errors

        trans, rot = pose_errors(np.stack([np.asarray(c.relative_pose) for c in verified]),
                                 np.array([c.query for c in verified]),
                                 np.array([c.match for c in verified]), np.asarray(dataset.poses))
        ev = self.cfg.evaluation
        plots.plot_pose_errors(trans, rot, ev.pose_translation_m, ev.pose_rotation_deg,
                               path / "pose_errors.png")

    def _plots(self, path: Path, dataset: Dataset[Any], descriptors: np.ndarray,
               queries: np.ndarray, matches: np.ndarray, scores: np.ndarray, ev: Evaluation,
               thr: float) -> None:
        plots.plot_difference_matrix(descriptors, path / "difference_matrix.png")
        if ev.curve is None or dataset.poses is None:
            return
        m = ev.metrics
        plots.plot_pr(ev.curve, path / "pr_curve.png",
                      f"{self.cfg.name}: max F1 {m['max_f1']:.3f}, "
                      f"R@100P {m['recall_at_100_precision']:.3f}")
        acc = (matches >= 0) & (scores >= thr)
        assert ev.correct is not None
        pairs = np.stack([queries, matches], 1)
        plots.plot_trajectory(dataset.poses[:, :2, 3], ev.true_pairs, pairs[acc & ev.correct],
                              pairs[acc & ~ev.correct], path / "trajectory.png")


def _read_frame(dataset: Dataset[Any], index: int) -> Any:
    """``dataset[index]``; a DataError (an unreadable or all-NaN scan) names the frame."""
    try:
        return dataset[index]
    except DataError as exc:
        raise DataError(f"frame {index}: {exc}") from exc


def _arrays(results: list[MatchResult]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    queries = np.array([r.query for r in results], dtype=np.int64)
    matches = np.array([r.best.index if r.best else -1 for r in results], dtype=np.int64)
    scores = np.array([r.score for r in results], dtype=np.float64)
    return queries, matches, scores


def _plain(d: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in d.items() if isinstance(v, (int, float, str, list))}
