"""Running a pipeline end to end: describe, cluster, match, evaluate, write results."""

from seqlpd.pipeline.pipeline import Pipeline, RunResult

__all__ = ["Pipeline", "RunResult"]
