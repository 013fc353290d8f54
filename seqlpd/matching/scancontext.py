"""The Scan Context matcher: ring-key KD-tree preselection, then the column-shift distance.

Distance between two scan contexts: 1 minus the mean cosine similarity of their columns
(sectors), over the columns that are non-empty in both, minimised over all circular column
shifts. The best shift also estimates the yaw between the scans. Every shift of the query is
scored against a candidate at once, with one matrix-vector product per candidate.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params
from seqlpd.core.matcher import Matcher
from seqlpd.errors import InputError
from seqlpd.types import Candidate

#: Score of a query that has no candidate left: no confidence at all (as seqlpd's matchers do).
NO_MATCH_SCORE = float("-inf")


class ScanContextMatcherParams(Params):
    """Scan Context matching parameters; the defaults are the paper's."""

    num_rings: int = Field(20, ge=1, le=1000, description="rings of the descriptors")
    num_sectors: int = Field(60, ge=2, le=3600, description="sectors of the descriptors")
    exclude_recent: int = Field(50, ge=0, description="only frames at least this many before "
                                                      "query_index are candidates")
    num_candidates: int = Field(10, ge=1, description="ring-key KD-tree candidates that get "
                                                      "the full distance")
    reverse_yaw_deg: float = Field(90.0, ge=0, le=180, description="a match whose yaw estimate "
                                                                  "exceeds this is flagged reverse")


def _unit_columns(mats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Columns scaled to unit length (empty ones stay 0) and the non-empty mask."""
    norms = np.linalg.norm(mats, axis=-2, keepdims=True)
    valid = norms[..., 0, :] > 0
    return np.divide(mats, norms, out=np.zeros_like(mats), where=norms > 0), valid


def shift_distances(query: np.ndarray, db_units: np.ndarray,
                    db_valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances and best shifts between one ``(R, S)`` query and ``K`` database matrices.

    ``db_units``/``db_valid`` come from :func:`_unit_columns` of the ``(K, R, S)`` database.
    Shift ``s`` means the database matrix rolled by ``s`` columns matches the query, i.e. the
    query scan is the database scan turned by ``+s`` sectors counter-clockwise. A pair with no
    column non-empty in both gets distance 1 (no evidence of similarity). A ``(V, R, S)``
    query holds variants of one scan (Scan Context's lateral offsets): each entry gets the
    smallest distance over variants and shifts, all from one matrix product.
    """
    variants = np.asarray(query, dtype=np.float32)
    if variants.ndim == 2:
        variants = variants[None]
    q_units, q_valid = _unit_columns(variants)
    v, r, n_sec = variants.shape
    shifts = np.arange(n_sec)
    # roll(q, -s)[:, j] = q[:, (j + s) % S], for every s at once
    cols = (shifts[:, None] + shifts[None, :]) % n_sec
    q_rolled = q_units[:, :, cols].transpose(0, 2, 1, 3).reshape(v * n_sec, r * n_sec)
    m_rolled = q_valid[:, cols].reshape(v * n_sec, n_sec).astype(np.float32)
    k = db_units.shape[0]
    # one product per database matrix, not one for all: a matrix-matrix product's rounding
    # depends on how many rows it holds, so an entry's distance would depend on the others
    # compared with it; this way it is a function of the pair (and no slower at these sizes)
    sums = np.empty((k, v * n_sec), dtype=np.float32)                   # (K, V * S_shift)
    for row, db_row in zip(sums, db_units.reshape(k, -1), strict=True):
        np.matmul(q_rolled, db_row, out=row)
    counts = db_valid.astype(np.float32) @ m_rolled.T                   # exact: small integers
    sim = np.divide(sums, counts, out=np.zeros_like(sums), where=counts > 0)
    best = np.argmax(sim, axis=1)
    return 1.0 - sim[np.arange(k), best], best % n_sec


def shift_to_yaw_deg(shift: np.ndarray | int, num_sectors: int) -> np.ndarray:
    """Column shift to yaw in degrees, wrapped to (-180, 180]."""
    yaw = np.asarray(shift, dtype=np.float64) * (360.0 / num_sectors)
    return 180.0 - (180.0 - yaw) % 360.0


def scan_context_distance(a: np.ndarray, b: np.ndarray, num_rings: int = 20) -> tuple[float, float]:
    """Distance and yaw (degrees, ``a`` relative to ``b``) between two flat descriptors."""
    qa = np.asarray(a, dtype=np.float32).reshape(num_rings, -1)
    units, valid = _unit_columns(np.asarray(b, dtype=np.float32).reshape(1, num_rings, -1))
    dist, shift = shift_distances(qa, units, valid)
    return float(dist[0]), float(shift_to_yaw_deg(shift[0], qa.shape[1]))


class ScanContextMatcher(Matcher[ScanContextMatcherParams]):
    """Scan Context retrieval: ring-key KD-tree, then the shift-minimised column distance."""

    name: ClassVar[str] = "scancontext"
    summary: ClassVar[str] = "Scan Context ring-key tree + column-shift distance (yaw aware)"

    def __init__(self, **params: object) -> None:
        super().__init__(**params)
        r, s = self.params.num_rings, self.params.num_sectors
        self._units = np.zeros((0, r, s), dtype=np.float32)
        self._valid = np.zeros((0, s), dtype=bool)
        self._keys = np.zeros((0, r), dtype=np.float32)
        self._tree: Any = None  # a scipy cKDTree once fitted (imported then: listing stays light)

    @property
    def expected_dim(self) -> int:
        """Descriptor length this matcher accepts: ``num_rings * num_sectors``."""
        return self.params.num_rings * self.params.num_sectors

    def _check(self, x: np.ndarray, what: str) -> np.ndarray:
        arr = np.asarray(x)
        if arr.ndim != 2 or arr.shape[1] != self.expected_dim:
            raise InputError(f"matcher '{self.name}': {what} has shape {arr.shape}; expected "
                             f"(N, {self.expected_dim}) = num_rings x num_sectors "
                             f"({self.params.num_rings} x {self.params.num_sectors}) "
                             f"scan context descriptors")
        if not np.isfinite(arr).all():
            raise InputError(f"matcher '{self.name}': {what} contains NaN or inf")
        return arr.astype(np.float32, copy=False)

    def _fit(self, database: np.ndarray) -> None:
        """Index ``(N, num_rings*num_sectors)`` descriptors; N may be 0."""
        r, s = self.params.num_rings, self.params.num_sectors
        mats = database.reshape(-1, r, s)
        self._units, self._valid = _unit_columns(mats)
        self._keys = mats.mean(axis=2)
        from scipy.spatial import cKDTree

        self._tree = cKDTree(self._keys) if len(database) else None

    def _preselect(self, key: np.ndarray, allowed: np.ndarray, want: int,
                   restricted: bool) -> np.ndarray:
        idx = np.flatnonzero(allowed)
        if idx.size <= want:
            return idx
        if restricted or self._tree is None:
            d = np.linalg.norm(self._keys[idx] - key, axis=1)
            return idx[np.argpartition(d, want - 1)[:want]]
        # Ask the tree for enough neighbours that `want` survive the exclusion.
        k = min(want + int((~allowed).sum()), allowed.size)
        _, nn = self._tree.query(key, k=k)
        nn = np.atleast_1d(nn)
        return nn[allowed[nn]][:want]

    def compare(self, query: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances and yaw estimates (degrees, query relative to entry) to database entries."""
        q = self._check(np.atleast_2d(query), "query")[-1]
        idx = np.asarray(indices, dtype=np.int64)
        dist, shift = shift_distances(q.reshape(self.params.num_rings, -1), self._units[idx],
                                      self._valid[idx])
        return dist, shift_to_yaw_deg(shift, self.params.num_sectors)

    def _match(self, query: np.ndarray, *, limit: int, candidates: np.ndarray | None,
               k: int) -> tuple[tuple[Candidate, ...], float]:
        """Best ``k`` entries below ``limit`` for the last descriptor of ``query``."""
        q = query[-1]
        allowed = np.zeros(self._keys.shape[0], dtype=bool)
        if candidates is None:
            allowed[:limit] = True
        else:
            allowed[candidates] = True
        key = q.reshape(self.params.num_rings, -1).mean(axis=1)
        pre = self._preselect(key, allowed, max(k, self.params.num_candidates),
                              candidates is not None)
        if pre.size == 0:
            return (), NO_MATCH_SCORE
        dist, yaw = self.compare(q, pre)
        order = np.lexsort((pre, dist))[:k]
        cands = tuple(Candidate(int(pre[i]), float(dist[i]),
                                reverse=bool(abs(yaw[i]) > self.params.reverse_yaw_deg))
                      for i in order)
        return cands, 1.0 - cands[0].distance
