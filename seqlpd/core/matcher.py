"""The matcher interface: a query (one descriptor or a recent sequence) against a database."""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np

from seqlpd.core.component import Component
from seqlpd.types import MatchResult


class Matcher(Component):
    """Ranks database entries for a query.

    The database is the sequence of map descriptors in the order they were recorded, so
    sequence matchers can walk along it. ``query`` is ``(L, D)``: the last ``L`` descriptors of
    the query stream, oldest first (``L == 1`` for a single frame). ``candidates`` restricts
    which database indices may be returned (the coarse step of coarse-to-fine search);
    ``None`` means all. ``query_index`` is the query's own position in the same stream, used
    to exclude recent frames; ``None`` for a separate query set.
    """

    kind: ClassVar[str] = "matcher"
    sequence_length: ClassVar[int] = 1

    @abstractmethod
    def fit(self, database: np.ndarray) -> None:
        """Index the ``(N, D)`` database."""

    @abstractmethod
    def match(self, query: np.ndarray, *, query_index: int | None = None,
              candidates: np.ndarray | None = None, k: int = 1) -> MatchResult:
        """Return up to ``k`` candidates, best first, with a decision score."""

    @property
    def window(self) -> int:
        """How many recent query descriptors :meth:`match` wants."""
        return self.sequence_length
