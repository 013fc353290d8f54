"""The matcher interface: a query (one descriptor or a recent sequence) against a database.

:meth:`Matcher.fit` and :meth:`Matcher.match` are template methods: they validate inputs,
decide which entries the query may match (:class:`~seqlpd.core.recent.RecentPolicy`), call
the subclass's ``_fit`` / ``_match``, and check what comes back.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import numpy as np

from seqlpd.core.component import Component, P
from seqlpd.core.recent import RecentPolicy
from seqlpd.errors import InputError
from seqlpd.types import Candidate, MatchResult


class Matcher(Component[P]):
    """Ranks database entries for a query.

    The database is the sequence of map descriptors in the order they were recorded, so
    sequence matchers can walk along it. ``query`` is ``(L, D)``: the last ``L`` descriptors of
    the query stream, oldest first (``L == 1`` for a single frame). ``candidates`` restricts
    which database indices may be returned (the coarse step of coarse-to-fine search);
    ``None`` means all. ``query_index`` is the query's own position in the same stream
    (``None`` for a separate query set).

    Which entries are too recent to match is decided once, by the caller's ``limit`` (the
    number of leading entries allowed); without one, by the matcher's own ``exclude_recent``
    parameter through the same :class:`RecentPolicy`.

    Implement ``_fit(database)`` and ``_match(query, limit=, candidates=, k=)``.

    Two optional inputs serve sequence matchers: ``travelled`` (metres travelled up to each
    database entry, given to :meth:`fit`) and ``query_travelled`` (the same for the query
    rows, given to :meth:`match`); inside ``_match`` they are ``self.travelled`` and
    ``self.query_travelled``. A matcher that needs them says so with ``needs_travelled``.
    ``distance_fn``, when set (by the assembly, from a descriptor with its own distance), is
    the pairwise distance ``(M, D) x (L, D) -> (M, L)`` to rank by instead of L2.
    """

    kind: ClassVar[str] = "matcher"
    sequence_length: ClassVar[int] = 1
    n_db: int = 0
    """Entries in the fitted database."""
    travelled: np.ndarray | None = None
    query_travelled: np.ndarray | None = None
    distance_fn: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    @property
    def needs_travelled(self) -> bool:
        """Whether fit/match need metres travelled (a sequence defined in metres)."""
        return False

    @property
    def window(self) -> int:
        """How many recent query descriptors :meth:`match` wants."""
        return self.sequence_length

    @property
    def expected_dim(self) -> int | None:
        """Descriptor length this matcher requires (``None``: any)."""
        return None

    @property
    def exclude_recent(self) -> int:
        """Newest frames a query may not match when the caller gives no ``limit``: the
        ``exclude_recent`` parameter if the matcher has one, else 0."""
        return int(getattr(self.params, "exclude_recent", 0))

    def fit(self, database: np.ndarray, travelled: np.ndarray | None = None) -> None:
        """Index the ``(N, D)`` database (N may be 0); ``travelled``: metres per entry."""
        db = np.asarray(database, dtype=np.float32)
        if db.ndim != 2 or (len(db) and db.shape[1] == 0):
            raise InputError(f"matcher '{self.name}': database must be (N, D) with non-empty "
                             f"descriptors (D >= 1; N may be 0), got shape {db.shape}")
        dim = self.expected_dim
        if dim is not None and len(db) and db.shape[1] != dim:
            raise InputError(f"matcher '{self.name}': database descriptors have dimension "
                             f"{db.shape[1]}, this matcher needs {dim}")
        self._check_finite(db, 0)
        self.travelled = self._check_travelled(travelled, len(db), "database")
        self._fit(np.ascontiguousarray(db))
        self.n_db = len(db)
        self._dim = int(db.shape[1])

    def extend(self, database: np.ndarray, travelled: np.ndarray | None = None) -> None:
        """The database grew: ``database`` is the fitted one with new rows appended (a view of
        a growing map). Only the new rows are checked, and ``_extend`` indexes them; a
        matcher without its own ``_extend`` is refitted."""
        db = np.asarray(database, dtype=np.float32)
        old = self.n_db
        if old == 0 or db.ndim != 2 or len(db) < old or db.shape[1] != self._dim:
            self.fit(db, travelled)
            return
        self._check_finite(db[old:], old)
        if self.needs_travelled or travelled is not None:
            t = self._check_travelled(travelled, len(db), "database", start=old - 1)
            if t is not None and self.travelled is not None and old and t[old - 1] != \
                    self.travelled[old - 1]:
                self.fit(db, travelled)
                return
            self.travelled = t
        self._extend(db, old)
        self.n_db = len(db)

    def _extend(self, database: np.ndarray, old: int) -> None:
        """Index rows ``old:`` of a validated database whose first ``old`` rows are indexed
        already; by default, index the whole of it again."""
        self._fit(np.ascontiguousarray(database))

    def match(self, query: np.ndarray, *, query_index: int | None = None,
              candidates: np.ndarray | None = None, k: int = 1,
              limit: int | None = None, query_travelled: np.ndarray | None = None
              ) -> MatchResult:
        """Up to ``k`` candidates, best (lowest distance) first, and a decision score
        (higher is more confident; ``-inf`` when nothing may be matched)."""
        if k < 1:
            raise InputError(f"matcher '{self.name}': k must be >= 1, got {k}")
        qi = -1 if query_index is None else int(query_index)
        n = self.n_db
        if limit is None:
            limit = RecentPolicy(frames=self.exclude_recent).limit(query_index, n)
        limit = int(min(max(limit, 0), n))
        q = self._check_query(query)
        cand = self._check_candidates(candidates, n, limit)
        if limit == 0 or (cand is not None and cand.size == 0):
            return MatchResult(qi, (), -np.inf)
        self.query_travelled = self._check_travelled(query_travelled, len(q), "query")
        try:
            found, score = self._match(q, limit=limit, candidates=cand, k=k)
        finally:
            self.query_travelled = None
        out = tuple(found)
        self._check_result(out, limit, cand, k)
        return MatchResult(qi, out, float(score) if out else -np.inf)

    @abstractmethod
    def _fit(self, database: np.ndarray) -> None:
        """Index a validated, finite ``(N, D)`` float32 database."""

    @abstractmethod
    def _match(self, query: np.ndarray, *, limit: int, candidates: np.ndarray | None,
               k: int) -> tuple[Sequence[Candidate], float]:
        """Rank entries ``< limit`` (and in ``candidates`` when given: sorted int64, all
        ``< limit``, non-empty) for a validated ``(L, D)`` query; return up to ``k``
        candidates best first and the decision score."""

    def _check_finite(self, rows: np.ndarray, offset: int) -> None:
        """Database rows (the first at index ``offset``) must hold no NaN or inf."""
        if not np.isfinite(rows).all():
            bad = offset + np.flatnonzero(~np.isfinite(rows).all(axis=1))
            raise InputError(f"matcher '{self.name}': {bad.size} database descriptors "
                             f"contain NaN or inf (first at row {int(bad[0])})")

    def _check_travelled(self, travelled: np.ndarray | None, n: int, what: str,
                         start: int = 0) -> np.ndarray | None:
        """The travelled distances as float64; only rows ``start:`` are checked (the rest
        were, when they were fitted), so a growing map costs O(new rows) per extend."""
        if travelled is None:
            if self.needs_travelled:
                raise InputError(f"matcher '{self.name}' measures sequences in metres, so the "
                                 f"{what} needs the metres travelled (give poses)")
            return None
        t = np.asarray(travelled, dtype=np.float64).ravel()
        if t.shape != (n,):
            raise InputError(f"matcher '{self.name}': {t.size} travelled distances for {n} "
                             f"{what} rows")
        tail = t[max(start, 0):]
        if not np.isfinite(tail).all() or (tail.size > 1 and (np.diff(tail) < 0).any()):
            raise InputError(f"matcher '{self.name}': the {what}'s travelled distances must be "
                             f"finite and non-decreasing (a pose missing?)")
        return t

    def _check_query(self, query: Any) -> np.ndarray:
        q = np.asarray(query, dtype=np.float32)
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[0] == 0:
            raise InputError(f"matcher '{self.name}': query must be (D,) or (L, D), got shape "
                             f"{np.shape(query)}")
        dim = getattr(self, "_dim", None) if self.n_db else self.expected_dim
        if dim is not None and q.shape[1] != dim:
            raise InputError(f"matcher '{self.name}': query descriptors have dimension "
                             f"{q.shape[1]}, the database has {dim}")
        if not np.isfinite(q).all():
            raise InputError(f"matcher '{self.name}': the query contains NaN or inf")
        return q

    def _check_candidates(self, candidates: np.ndarray | None, n: int, limit: int
                          ) -> np.ndarray | None:
        if candidates is None:
            return None
        c = np.asarray(candidates).ravel()
        if c.size and not np.issubdtype(c.dtype, np.integer):
            raise InputError(f"matcher '{self.name}': candidates must be integer indices, "
                             f"got dtype {c.dtype}")
        c = c.astype(np.int64, copy=False)
        if c.size and (c.min() < 0 or c.max() >= n):
            raise InputError(f"matcher '{self.name}': candidate indices must lie in [0, {n}); "
                             f"got range [{c.min()}, {c.max()}]")
        return c[c < limit]

    def _check_result(self, found: tuple[Candidate, ...], limit: int,
                      cand: np.ndarray | None, k: int) -> None:
        if len(found) > k:
            raise InputError(f"matcher '{self.name}' returned {len(found)} candidates for "
                             f"k={k}")
        idx = np.array([c.index for c in found], dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= limit):
            raise InputError(f"matcher '{self.name}' returned entry {int(idx.max())}, outside "
                             f"the {limit} entries the query may match")
        if cand is not None and idx.size and not np.isin(idx, cand).all():
            raise InputError(f"matcher '{self.name}' returned an entry outside the given "
                             f"candidates")
