"""Verifying a query's ranked candidates: the one routine both modes call.

The offline pipeline and the online detector hand it the same things (the query's points, the
candidates best first, a way to fetch each candidate's stored points and descriptor), so a
config gives the same verified closures in either mode. Both verify a query with the points a
map would store of it (:func:`stride_points`), not its raw scan: the two sides of a pair are
then prepared alike, a query's verifier preparations serve again when it is soon a candidate
(a verifier such as ``gicp`` remembers recent scans by their points), and a dense HDL-64 query
is prepared at 8,192 points, not at its raw scan's 100,000 and more.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.core.verifier import Verification, Verifier
from seqlpd.errors import InputError
from seqlpd.types import Candidate


def stride_points(points: np.ndarray, keep: int, voxel: float = 0.0) -> np.ndarray:
    """At most ``keep`` xyz points of a cloud (what a map stores, and what is verified): the
    centroids of ``voxel``-sized cells when ``voxel > 0``, then evenly strided.

    The voxels first make the density even; striding a raw scan alone keeps the dense near
    field and thins the far field to gaps wider than the verifier's inlier distance (on a
    real HDL-64 scan cut to 8,192 points, that lowered a true pair's fitness from 0.90 to
    0.75: ``python benchmarks/real_pair.py [--keep-voxel 0]``). Deterministic, unlike a
    random subset."""
    xyz = np.asarray(points)[:, :3]
    if voxel > 0 and len(xyz):
        from seqlpd.data.submaps import voxel_downsample

        xyz = voxel_downsample(xyz, voxel)
    if len(xyz) <= keep:
        return np.ascontiguousarray(xyz, dtype=np.float32).copy()
    return np.ascontiguousarray(xyz[np.linspace(0, len(xyz) - 1, keep).astype(np.int64)],
                                dtype=np.float32)


def verify_candidates(verifier: Verifier[Any], descriptor: DescriptorExtractor[Any],
                      query_points: np.ndarray, query_descriptor: np.ndarray,
                      candidates: Sequence[Candidate],
                      points_of: Callable[[int], np.ndarray | None],
                      descriptor_of: Callable[[int], np.ndarray]
                      ) -> tuple[Candidate, Verification] | None:
    """The first candidate (best first) the verifier accepts, with its verification.

    Each registration starts from the descriptor's ``relative_yaw`` estimate when it has one.
    ``points_of(index)`` is the stored scan of a candidate; None is an error, since a closure
    that cannot be verified must not be accepted unverified.
    """
    for c in candidates:
        match_points = points_of(c.index)
        if match_points is None:
            raise InputError(f"entry {c.index} has no stored points to verify against "
                             f"(keep_points=0, or added without points)")
        yaw = descriptor.relative_yaw(query_descriptor, descriptor_of(c.index))
        if yaw is not None and not np.isfinite(yaw):
            raise InputError(f"descriptor '{descriptor.name}' returned relative_yaw {yaw} for "
                             f"entry {c.index}; it must be a finite angle in radians or None")
        v = verifier.verify(query_points, match_points, initial_yaw=yaw)
        if v.accepted:
            return c, v
    return None
