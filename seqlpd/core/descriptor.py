"""The descriptor extractor interface: point clouds in, ``(B, D)`` float32 out."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from seqlpd.core.component import Component, P
from seqlpd.errors import ComponentError, InputError, SeqlpdError

#: The invariances a descriptor may claim; the conformance kit checks each claim.
KNOWN_INVARIANCES = ("yaw", "point_order", "translation")


class DescriptorExtractor(Component[P]):
    """Turns point clouds into global place descriptors.

    Implement :meth:`_describe` for a batch of already-validated clouds; callers use
    :meth:`describe`, which checks inputs and outputs (shape, and finite values: a
    descriptor with NaN or inf is an error here, never stored). ``dim`` is the length.

    Optional capabilities, each with a default that claims nothing:

    * ``invariances``: transformations of the cloud that leave the descriptor unchanged
      (names from :data:`KNOWN_INVARIANCES`);
    * :meth:`relative_yaw`: the yaw between two described scans, as a verifier's seed;
    * :meth:`checkpoint_identity`: what learned state the descriptor loads;
    * :meth:`from_dataset`: descriptors taken from a dataset that carries them;
    * :meth:`distance`: its own pairwise distance, which matchers then rank by;
    * :meth:`key`: a short key whose L2 distance pre-ranks candidates (the ``nearest`` coarse
      step), for a descriptor whose own distance is costly.
    """

    kind: ClassVar[str] = "descriptor"
    min_points: ClassVar[int] = 1
    invariances: ClassVar[tuple[str, ...]] = ()
    describes_points: ClassVar[bool] = True
    """False for an extractor that only takes descriptors from a dataset (``from_dataset``)."""

    @property
    @abstractmethod
    def dim(self) -> int:
        """Length D of one descriptor."""

    @abstractmethod
    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        """Describe validated ``(N_i, >=3)`` float clouds; return ``(B, dim)``."""

    def describe(self, clouds: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
        """Describe a batch of clouds: a ``(B, N, C)`` array or a list of ``(N_i, C)`` arrays."""
        batch = check_clouds(clouds, min_points=self.min_points, who=self.name)
        try:
            out = np.asarray(self._describe(batch), dtype=np.float32)
        except SeqlpdError:
            raise
        except Exception as exc:  # a plugin's bug gets the component's name, not a bare trace
            raise ComponentError(f"descriptor '{self.name}' failed on a batch of {len(batch)} "
                                 f"clouds: {type(exc).__name__}: {exc}") from exc
        if out.shape != (len(batch), self.dim):
            raise InputError(f"descriptor '{self.name}' returned shape {out.shape}, "
                             f"expected ({len(batch)}, {self.dim})")
        if not np.isfinite(out).all():
            rows = np.flatnonzero(~np.isfinite(out).all(axis=1))
            raise InputError(f"descriptor '{self.name}' returned NaN or inf for cloud "
                             f"{int(rows[0])} ({rows.size} of {len(batch)} in the batch); "
                             f"check its weights and parameters")
        return out

    def describe_one(self, cloud: np.ndarray) -> np.ndarray:
        """Describe a single ``(N, C)`` cloud; returns ``(dim,)``."""
        return self.describe([cloud])[0]

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Pairwise distances ``(M, D) x (L, D) -> (M, L)``: L2, unless the descriptor has
        its own (override it, e.g. Scan Context's column-shift distance); matchers rank by
        it when ``has_own_distance``."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        d2 = (a * a).sum(1)[:, None] - 2.0 * a @ b.T + (b * b).sum(1)[None]
        return np.sqrt(np.maximum(d2, 0.0))

    @property
    def has_own_distance(self) -> bool:
        """Whether :meth:`distance` is the descriptor's own rather than L2."""
        return type(self).distance is not DescriptorExtractor.distance

    def key(self, descriptors: np.ndarray) -> np.ndarray:
        """Coarse keys ``(N, D) -> (N, K)`` whose L2 distances pre-rank candidates for the
        ``nearest`` search before the matcher's own distance ranks them; the default is the
        descriptor itself (override it when :meth:`distance` is costly or not L2, e.g. Scan
        Context's rotation-invariant ring keys)."""
        return np.asarray(descriptors, dtype=np.float32)

    @property
    def has_key(self) -> bool:
        """Whether :meth:`key` is the descriptor's own rather than the descriptor itself."""
        return type(self).key is not DescriptorExtractor.key

    def relative_yaw(self, query: np.ndarray, match: np.ndarray) -> float | None:
        """The yaw (radians) of the relative pose that maps the query scan's points into the
        match scan's frame, estimated from their descriptors: a verifier's starting yaw.
        ``None`` when the descriptor cannot tell (the default)."""
        return None

    def from_dataset(self, dataset: Any) -> np.ndarray | None:
        """Descriptors this extractor takes from the dataset instead of computing them from
        its scans (``(N, dim)``), or None (the default: describe each frame's points)."""
        return None

    def checkpoint_identity(self) -> dict[str, Any] | None:
        """The learned state this descriptor loads (e.g. ``{"trained": True, "sha256":
        ...}``), for caches and run records; ``None`` for a hand-crafted descriptor."""
        return None


def check_clouds(clouds: Sequence[np.ndarray] | np.ndarray, *, min_points: int,
                 who: str) -> list[np.ndarray]:
    """Validate a batch of clouds and return them as a list of float arrays."""
    if isinstance(clouds, np.ndarray):
        if clouds.ndim == 2:
            raise InputError(f"{who}: got a single (N, C) cloud; pass a batch [cloud] "
                             f"or a (B, N, C) array")
        batch = list(clouds)
    else:
        batch = list(clouds)
    if not batch:
        raise InputError(f"{who}: empty batch of clouds")
    out = []
    for i, cloud in enumerate(batch):
        arr = np.asarray(cloud)
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise InputError(f"{who}: cloud {i} has shape {arr.shape}; expected (N, 3) or (N, 4)")
        if arr.shape[0] < min_points:
            raise InputError(f"{who}: cloud {i} has {arr.shape[0]} points; "
                             f"at least {min_points} are needed")
        if not np.isfinite(arr[:, :3]).all():
            bad = int((~np.isfinite(arr[:, :3])).any(axis=1).sum())
            raise InputError(f"{who}: cloud {i} has {bad} points with NaN or inf coordinates; "
                             f"drop them first (the readers do and report the count)")
        out.append(arr)
    return out
