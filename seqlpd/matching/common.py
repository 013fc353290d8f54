"""Helpers shared by matchers: query validation and the recent-frame exclusion."""

from __future__ import annotations

import numpy as np

from seqlpd.core.clusterer import check_descriptors
from seqlpd.errors import InputError


def check_query(query: np.ndarray, *, dim: int | None, who: str) -> np.ndarray:
    """Validate a query: one ``(D,)`` descriptor or an ``(L, D)`` sequence, oldest first."""
    q = np.asarray(query)
    if q.ndim == 1:
        q = q[None, :]
    return check_descriptors(q, who=who, dim=dim)


def allowed_limit(n_db: int, query_index: int | None, exclude_recent: int) -> int:
    """Number of leading database entries a query may match (recent frames excluded)."""
    if query_index is None:
        return n_db
    if query_index < 0:
        raise InputError(f"query_index must be >= 0, got {query_index}")
    return int(max(0, min(n_db, query_index - exclude_recent + 1)))


def restrict(candidates: np.ndarray | None, limit: int) -> np.ndarray | None:
    """Candidate indices below ``limit`` (None stays None: every allowed entry)."""
    if candidates is None:
        return None
    c = np.asarray(candidates, dtype=np.int64)
    return c[c < limit]
