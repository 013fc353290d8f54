"""LPD-Net's hand-crafted local features, fully vectorised.

Each point's neighbourhood is its ``k`` nearest neighbours, the point itself included, found
with one :class:`scipy.spatial.cKDTree` query for the whole cloud. The covariance of the
neighbours (centred on their mean, divided by ``k - 1``) gives the features; the 2D ones use
the closed-form eigenvalues of its x-y block, so no per-point Python loop remains.

Feature names (LPD-Net's order for the ten; LPD-Light uses the last four)::

    curvature_change  lambda3 / sum(lambda)
    omnivariance      (lambda1 lambda2 lambda3)^(1/3) / sum(lambda)
    linearity         (lambda1 - lambda2) / lambda1
    eigen_entropy     -sum(e_i ln e_i), e_i = lambda_i / sum(lambda)
    density           k / (4/3 pi r_k^3), r_k the distance to the farthest neighbour
    verticality       1 - |n_z|, n the eigenvector (a column) of the smallest eigenvalue
    dz                max(z - min z) over the neighbours
    vz                population variance of (z - min z)
    s2d               mu1 + mu2, the eigenvalues of the x-y covariance block
    l2d               mu2 / mu1

With ``adaptive=True`` each point picks its own ``k`` from ``k_range`` (step ``k_step``) as
the one whose normalised eigenvalues have the smallest entropy, as LPD-Net does. All
candidate covariances come from prefix sums over one query of ``k_max`` neighbours.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from seqlpd.errors import InputError

logger = logging.getLogger(__name__)

LPD_NET_FEATURES: tuple[str, ...] = (
    "curvature_change", "omnivariance", "linearity", "eigen_entropy", "density",
    "verticality", "dz", "vz", "s2d", "l2d",
)
LPD_LIGHT_FEATURES: tuple[str, ...] = ("dz", "vz", "s2d", "l2d")
_EIGEN_FEATURES = frozenset(LPD_NET_FEATURES[:6]) - {"density"}


def local_features(points: np.ndarray, *, k: int = 20,
                   features: Sequence[str] = LPD_LIGHT_FEATURES, adaptive: bool = False,
                   k_range: tuple[int, int] = (20, 100), k_step: int = 10,
                   normalise: bool = True, workers: int = -1) -> np.ndarray:
    """Compute LPD-Net local features of one ``(N, >=3)`` cloud; returns ``(N, F)`` float32.

    ``features`` picks names from :data:`LPD_NET_FEATURES`, in the order wanted. With
    ``normalise`` each feature is min-max scaled over the cloud's finite values, then NaN
    becomes 0 and inf becomes 1 (a flat neighbourhood gives ``l2d = 0/0``, for instance).
    """
    pts = _check_points(points, k_range[1] if adaptive else k)
    unknown = [f for f in features if f not in LPD_NET_FEATURES]
    if unknown or not features:
        raise InputError(f"unknown local feature(s) {unknown or '(none given)'}; "
                         f"valid: {', '.join(LPD_NET_FEATURES)}")
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False)
    if adaptive:
        lo, hi = k_range
        if not (3 <= lo <= hi) or k_step < 1:
            raise InputError(f"k_range must satisfy 3 <= k_min <= k_max and k_step >= 1; "
                             f"got k_range={k_range}, k_step={k_step}")
        dist, idx = tree.query(pts, k=hi, workers=workers)
        stats = _adaptive_stats(pts, idx, dist, np.arange(lo, hi + 1, k_step))
    else:
        if k < 3:
            raise InputError(f"k must be at least 3 (got {k})")
        dist, idx = tree.query(pts, k=k, workers=workers)
        stats = _fixed_stats(pts, idx, dist, full=bool(_EIGEN_FEATURES & set(features)))
    out = _features_from_stats(stats, features)
    return normalise_features(out) if normalise else out.astype(np.float32)


def normalise_features(feats: np.ndarray) -> np.ndarray:
    """Min-max scale each column over its finite values; then NaN -> 0 and inf -> 1."""
    f = np.asarray(feats, dtype=np.float64)
    finite = np.isfinite(f)
    masked_lo = np.where(finite, f, np.inf).min(axis=0)
    masked_hi = np.where(finite, f, -np.inf).max(axis=0)
    span = masked_hi - masked_lo
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = (f - masked_lo) / span
    # A constant column carries no information: 0 rather than 0/0.
    scaled[:, ~(span > 0)] = np.where(finite[:, ~(span > 0)], 0.0, f[:, ~(span > 0)])
    return np.nan_to_num(scaled, nan=0.0, posinf=1.0, neginf=0.0).astype(np.float32)


def _check_points(points: np.ndarray, k: int) -> np.ndarray:
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise InputError(f"local features: cloud has shape {arr.shape}; expected (N, 3) or (N, 4)")
    if arr.shape[0] < k + 1:
        raise InputError(f"local features: cloud has {arr.shape[0]} points but k={k} "
                         f"neighbourhoods need at least {k + 1}")
    xyz = np.ascontiguousarray(arr[:, :3], dtype=np.float64)
    if not np.isfinite(xyz).all():
        bad = int((~np.isfinite(xyz)).any(axis=1).sum())
        raise InputError(f"local features: cloud has {bad} points with NaN or inf coordinates; "
                         f"drop them first")
    return xyz


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))   # xx xy xz yy yz zz


def _neighbour_coords(pts: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Neighbour coordinates relative to their query point, component-first: ``(3, N, k)``.

    Relative coordinates keep the sum-based covariance well conditioned; the component-first
    layout makes every reduction run over contiguous memory.
    """
    t = np.ascontiguousarray(pts.T)
    rel = np.take(t, idx, axis=1)   # np.take beats fancy indexing here by about a third
    rel -= t[:, :, None]
    return rel


def _cov6(rel: np.ndarray, stop: np.ndarray | None = None,
          pairs: tuple[tuple[int, int], ...] = _PAIRS) -> np.ndarray:
    """Covariances (``pairs`` of axes; by default xx xy xz yy yz zz) from ``(3, N, k)``
    coordinates.

    Without ``stop`` it uses all k neighbours and returns ``(N, len(pairs))``; with ``stop``
    (candidate neighbourhood sizes, ascending) it returns ``(N, len(stop), 6)`` from running
    sums.
    """
    if stop is None:
        k = rel.shape[2]
        s1 = rel.sum(axis=2)                                       # (3, N)
        s2 = np.stack([np.einsum("nk,nk->n", rel[i], rel[j]) for i, j in pairs])
        kk: np.ndarray | float = float(k)
    else:
        starts = np.concatenate([[0], stop[:-1]])
        s1 = np.cumsum(np.add.reduceat(rel, starts, axis=2), axis=2)          # (3, N, K)
        s2 = np.stack([np.cumsum(np.add.reduceat(rel[i] * rel[j], starts, axis=1), axis=1)
                       for i, j in pairs])                                     # (6, N, K)
        kk = stop.astype(np.float64)[None, :]
    cov = np.stack([(s2[c] - s1[i] * s1[j] / kk) / (kk - 1) for c, (i, j) in enumerate(pairs)],
                   axis=-1)
    return cov


def _fixed_stats(pts: np.ndarray, idx: np.ndarray, dist: np.ndarray,
                 full: bool = True) -> dict[str, np.ndarray]:
    """Statistics of fixed-size neighbourhoods; ``full=False`` skips the xz, yz and zz
    covariances that only the 3D eigen features need (LPD-Light's four do not)."""
    k = idx.shape[1]
    rel = _neighbour_coords(pts, idx)
    z = rel[2]
    # Population variance of z from the same running sums as the covariance.
    mz = z.sum(axis=1) / k
    vz = np.maximum(np.einsum("nk,nk->n", z, z) / k - mz * mz, 0.0)
    out = {"dz": z.max(axis=1) - z.min(axis=1), "vz": vz, "r": dist[:, -1],
           "k": np.full(len(pts), k, dtype=np.float64)}
    if full:
        out["cov6"] = _cov6(rel)
        out["cov_xy"] = out["cov6"][:, [0, 1, 3]]
    else:
        out["cov_xy"] = _cov6(rel, pairs=((0, 0), (0, 1), (1, 1)))
    return out


def _adaptive_stats(pts: np.ndarray, idx: np.ndarray, dist: np.ndarray,
                    ks: np.ndarray) -> dict[str, np.ndarray]:
    n = len(pts)
    rel = _neighbour_coords(pts, idx)
    cov6 = _cov6(rel, ks)                                          # (N, K, 6)
    lam = np.clip(_sym3_eigvals(cov6), 0.0, None)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = lam / lam.sum(axis=-1, keepdims=True)
        ent = -(e * np.log(np.where(e > 0, e, 1.0))).sum(axis=-1)
    ent = np.where(np.isfinite(ent), ent, np.inf)
    best = ent.argmin(axis=1)                       # (N,), the smallest k on ties
    rows = np.arange(n)
    k_sel = ks[best]
    z = rel[2]
    inside = np.arange(idx.shape[1])[None, :] < k_sel[:, None]
    zmax = np.where(inside, z, -np.inf).max(axis=1)
    zmin = np.where(inside, z, np.inf).min(axis=1)
    mz = np.where(inside, z, 0.0).sum(axis=1) / k_sel
    vz = np.where(inside, (z - mz[:, None]) ** 2, 0.0).sum(axis=1) / k_sel
    return {"cov6": cov6[rows, best], "cov_xy": cov6[rows, best][:, [0, 1, 3]],
            "dz": zmax - zmin, "vz": vz,
            "r": dist[rows, k_sel - 1], "k": k_sel.astype(np.float64)}


def _sym3_eigvals(c: np.ndarray) -> np.ndarray:
    """Closed-form eigenvalues (descending) of symmetric 3x3 matrices given as ``(..., 6)``."""
    a, b, cc, d, e, f = np.moveaxis(c, -1, 0)
    q = (a + d + f) / 3.0
    p1 = b * b + cc * cc + e * e
    p2 = (a - q) ** 2 + (d - q) ** 2 + (f - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    safe = np.where(p > 0, p, 1.0)
    ba, bd, bf = (a - q) / safe, (d - q) / safe, (f - q) / safe
    bb, bc, be = b / safe, cc / safe, e / safe
    det = ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc)
    phi = np.arccos(np.clip(det / 2.0, -1.0, 1.0)) / 3.0
    l1 = q + 2.0 * p * np.cos(phi)
    l3 = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.stack([l1, 3.0 * q - l1 - l3, l3], axis=-1)


def _features_from_stats(stats: dict[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    cxy = stats["cov_xy"]   # the x-y block: xx, xy, yy
    out: dict[str, np.ndarray] = {"dz": stats["dz"], "vz": stats["vz"]}
    with np.errstate(invalid="ignore", divide="ignore"):
        if {"s2d", "l2d"} & set(names):
            a, b, c = cxy[:, 0], cxy[:, 1], cxy[:, 2]
            half_tr = 0.5 * (a + c)
            disc = np.sqrt(0.25 * (a - c) ** 2 + b * b)
            mu1, mu2 = half_tr + disc, np.maximum(half_tr - disc, 0.0)
            out["s2d"], out["l2d"] = mu1 + mu2, mu2 / mu1
        if "density" in names:
            out["density"] = stats["k"] / (4.0 / 3.0 * np.pi * stats["r"] ** 3)
        if _EIGEN_FEATURES & set(names):
            cov = stats["cov6"][:, [0, 1, 2, 1, 3, 4, 2, 4, 5]].reshape(-1, 3, 3)
            w, v = np.linalg.eigh(cov)              # ascending; v[:, :, j] is eigenvector j
            lam = np.clip(w[:, ::-1], 0.0, None)    # lambda1 >= lambda2 >= lambda3
            total = lam.sum(axis=1)
            e = lam / total[:, None]
            out["curvature_change"] = lam[:, 2] / total
            out["omnivariance"] = np.cbrt(lam.prod(axis=1)) / total
            out["linearity"] = (lam[:, 0] - lam[:, 1]) / lam[:, 0]
            out["eigen_entropy"] = -(e * np.log(np.where(e > 0, e, 1.0))).sum(axis=1)
            # The normal is the *column* of the smallest eigenvalue (LPD-Net's code reads a row).
            out["verticality"] = 1.0 - np.abs(v[:, 2, 0])
    return np.stack([out[name] for name in names], axis=1)
