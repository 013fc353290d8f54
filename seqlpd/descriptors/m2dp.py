"""M2DP, the multi-view 2D projection descriptor (He, Wang, Zhang, IROS 2016).

The cloud is centred and rotated into its PCA frame. It is then projected onto ``p * q`` planes
whose normals sweep azimuths ``linspace(-pi/2, pi/2, p)`` and elevations
``linspace(0, pi/2, q)``. Each projection is binned into ``t`` angle bins times ``l`` rings
whose edges are the squares of ``linspace(0, sqrt(max_rho), l + 1)``. The normalised counts
form the rows of the signature matrix ``A`` ``(p*q, t*l)``. The descriptor is ``[u1; v1]``,
the first left and right singular vectors of ``A``.

The authors' MATLAB code (``M2DP.m`` and ``CountVote2D.c``) fixes conventions that the paper
leaves open. They are followed here so that the results match theirs:

* the PCA axes are sorted by decreasing variance, and each axis is signed so that its
  largest-magnitude entry is positive (the sign rule of MATLAB's ``pca``);
* a plane's in-plane x axis is the projection of ``[1, 0, 0]`` onto the plane and is *not*
  normalised; the y axis is ``cross(normal, x axis)``;
* a value falls in the first bin whose upper edge exceeds it, otherwise in the last bin;
* each row of ``A`` is ordered ring-major: column ``ring * t + angle_bin``.

The SVD leaves the joint sign of ``(u1, v1)`` open, and MATLAB's ``svd`` output follows
whatever LAPACK returns. ``A`` has no negative entries, so its leading singular vectors can be
chosen entrywise non-negative (Perron-Frobenius). Here the pair is flipped, when needed, so that
``sum(u1) + sum(v1) > 0``. To compare with a MATLAB descriptor ``d``, use ``sign(sum(d)) * d``.

``sign_rule="skew"`` goes beyond the paper: each PCA axis is signed so that the third moment
of the points along it is positive. The sign then depends on the cloud's shape alone, so the
descriptor does not change when the cloud is rotated, for example by 180 degrees about z, as on
a road driven the other way. MATLAB's rule ties the sign to the sensor's axes instead. An axis
whose third moment is numerically zero keeps MATLAB's sign.

Speed: there is no Python loop over points. Points go through in blocks of ``_BLOCK``
points, projected onto all planes with one matrix product per axis. Bin indices are computed
in float32. A (point, plane) pair whose float32 bin coordinate lies within ``_AMBIGUOUS`` of a
bin edge, or whose projection lies within ``_SMALL_RHO * max_rho`` of the plane's origin, is
binned again in float64 with the exact MATLAB rule. The counts are therefore those of a
float64 computation. BLAS is held to one thread meanwhile (see :func:`single_threaded_blas`).
"""

from __future__ import annotations

import functools
from contextlib import AbstractContextManager, nullcontext
from typing import Any, ClassVar, Literal, cast

import numpy as np
from pydantic import Field, model_validator

from seqlpd.core.component import Params as ComponentParams
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.errors import InputError

SignRule = Literal["matlab", "skew"]

_BLOCK = 1024  # points per block: the float32 work arrays for 64 planes stay in L2 cache
# float32 bins are trusted only farther than _AMBIGUOUS (in bin units) from an edge, and only
# where rho >= _SMALL_RHO * max_rho: there the float32 projection's rounding (about 5e-7 *
# max_rho) moves the angle by under 5e-4 of a bin.
_AMBIGUOUS = 1e-3
_SMALL_RHO = 5e-3
_SKEW_RTOL = 1e-9  # a third moment below this fraction of sum(|x|^3) counts as zero


@functools.cache
def _blas_controller() -> Any:
    try:
        from threadpoolctl import ThreadpoolController  # ships with scikit-learn
    except ImportError:
        return None
    return ThreadpoolController()


def single_threaded_blas() -> AbstractContextManager[Any]:
    """Limit BLAS to one thread: the tiny products here only pay for multi-threading, and on a
    loaded machine a spinning BLAS thread pool made M2DP several times slower."""
    controller = _blas_controller()
    return nullcontext() if controller is None else controller.limit(limits=1, user_api="blas")


def plane_axes(p: int, q: int) -> tuple[np.ndarray, np.ndarray]:
    """In-plane x and y axes ``(p*q, 3)`` of the projection planes, azimuth-major as in MATLAB."""
    azimuth = np.linspace(-np.pi / 2, np.pi / 2, p)
    elevation = np.linspace(0.0, np.pi / 2, q)
    grid_az, grid_el = np.meshgrid(azimuth, elevation, indexing="ij")
    az, el = grid_az.ravel(), grid_el.ravel()
    normal = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)
    x_axis = np.array([1.0, 0.0, 0.0]) - normal[:, :1] * normal
    y_axis = np.cross(normal, x_axis)
    return x_axis, y_axis


def pca_axes(centred: np.ndarray, sign_rule: SignRule = "matlab") -> np.ndarray:
    """Principal axes of a centred ``(N, 3)`` cloud as columns, by decreasing variance, signed."""
    _, vectors = np.linalg.eigh(centred.T @ centred)
    axes = vectors[:, ::-1].copy()
    cols = np.arange(3)
    matlab_sign = np.sign(axes[np.argmax(np.abs(axes), axis=0), cols])
    signs = np.where(matlab_sign == 0, 1.0, matlab_sign)
    if sign_rule == "skew":
        coords = centred @ axes
        third = np.sum(coords**3, axis=0)
        scale = np.sum(np.abs(coords) ** 3, axis=0)
        decided = np.abs(third) > _SKEW_RTOL * np.maximum(scale, np.finfo(float).tiny)
        signs = np.where(decided, np.sign(third), signs)
    return axes * signs


def bin_edges(t: int, l: int, max_rho: float) -> tuple[np.ndarray, np.ndarray]:  # noqa: E741
    """Angle edges ``linspace(-pi, pi, t+1)``; ring edges ``linspace(0, sqrt(max_rho), l+1)**2``."""
    theta = np.linspace(-np.pi, np.pi, t + 1)
    rho = np.linspace(0.0, np.sqrt(max_rho), l + 1) ** 2
    rho[-1] += 0.001  # as in M2DP.m; with the last-bin rule it changes nothing
    return theta, rho


def exact_bins(u: np.ndarray, v: np.ndarray, theta_edges: np.ndarray,
               rho_edges: np.ndarray) -> np.ndarray:
    """Bin code ``ring * t + angle`` of float64 in-plane coordinates by the MATLAB rule."""
    t, l = len(theta_edges) - 1, len(rho_edges) - 1  # noqa: E741
    # + 0.0 turns -0.0 into +0.0: a point projecting exactly onto the plane's origin (all
    # points do on the degenerate plane with normal [1, 0, 0] that an odd p creates) gets
    # angle atan2(0, 0) = 0, instead of +-pi depending on the sign of a zero.
    u, v = u + 0.0, v + 0.0
    # searchsorted(side="right") over the upper edges but the last one gives the first bin
    # whose upper edge exceeds the value, and t-1 (the last bin) when none does.
    angle = np.searchsorted(theta_edges[1:t], np.arctan2(v, u), side="right")
    ring = np.searchsorted(rho_edges[1:l], np.hypot(u, v), side="right")
    return (ring * t + angle).astype(np.int32)


def fast_bins(block: np.ndarray, to_u: np.ndarray, to_v: np.ndarray, t: int, l: int,  # noqa: E741
              max_rho: float, block32: np.ndarray | None = None) -> np.ndarray:
    """Flat bin codes ``plane * t*l + ring * t + angle`` of a centred float64 ``(n, 3)`` block.

    ``to_u`` and ``to_v`` ``(3, planes)`` map points to in-plane coordinates; ``block32`` is
    the block as float32, when the caller already has it. The codes equal :func:`exact_bins`
    applied in float64.

    The work is done in float32; pairs that float32 cannot bin with certainty (near an edge,
    or so close to the plane's origin that the projection's rounding could move the angle
    across an edge) are binned again from the float64 coordinates.
    """
    n_planes = to_u.shape[1]
    b32 = block.astype(np.float32) if block32 is None else block32
    # Scaling both coordinates by scale**2 leaves the angle alone and makes
    # sqrt(sqrt(u**2 + v**2)) = l * sqrt(rho / max_rho), the ring coordinate.
    scale = l / np.sqrt(max_rho)
    u32 = b32 @ (to_u * scale**2).astype(np.float32)
    v32 = b32 @ (to_v * scale**2).astype(np.float32)
    # Bin coordinates c (bin k holds k <= c < k+1), stored as g = c - 0.5: then rint(g) is the
    # bin and |g - rint(g)| = |frac(c) - 0.5| nears 0.5 at an edge. Values just outside the
    # range (an angle of exactly +-pi, a point at max_rho) are near an edge, so their bins
    # are always recomputed and never need clipping here.
    angle = np.arctan2(v32, u32)
    angle *= np.float32(t / (2 * np.pi))
    angle += np.float32(t / 2 - 0.5)
    ring = np.multiply(u32, u32, out=u32)
    ring += np.multiply(v32, v32, out=v32)
    np.sqrt(ring, out=ring)
    np.sqrt(ring, out=ring)  # sqrt(rho): the ring edges are uniform in it
    ring -= np.float32(0.5)
    near = ring < np.float32(l * np.sqrt(_SMALL_RHO) - 0.5)
    whole_a = np.rint(angle)
    whole_r = np.rint(ring)
    angle -= whole_a
    np.abs(angle, out=angle)
    ring -= whole_r
    np.abs(ring, out=ring)
    np.maximum(angle, ring, out=angle)
    near |= angle > np.float32(0.5 - _AMBIGUOUS)
    # Bin numbers are small integers, exact in float32 (p*q*t*l <= 2**24 is checked upstream).
    whole_r *= np.float32(t)
    whole_r += whole_a
    whole_r += np.arange(n_planes, dtype=np.float32) * np.float32(t * l)
    code = whole_r.astype(np.intp).ravel()
    flat = np.flatnonzero(near)
    if len(flat):
        rows, cols = np.divmod(flat, n_planes)
        pts = block[rows]
        u = np.einsum("ij,ji->i", pts, to_u[:, cols])
        v = np.einsum("ij,ji->i", pts, to_v[:, cols])
        code[flat] = exact_bins(u, v, *bin_edges(t, l, max_rho)) + cols * (t * l)
    return code


def signature_matrix(points: np.ndarray, p: int = 4, q: int = 16, t: int = 16, l: int = 8,  # noqa: E741
                     sign_rule: SignRule = "matlab") -> np.ndarray:
    """The ``(p*q, t*l)`` M2DP signature matrix of one ``(N, >=3)`` cloud (counts / N)."""
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    centred = xyz - xyz.mean(axis=0)
    max_rho = float(np.sqrt(np.max(np.einsum("ij,ij->i", centred, centred))))
    if not max_rho > 0.0:
        raise InputError(f"m2dp: all {len(xyz)} points of the cloud coincide; "
                         f"M2DP needs a cloud with spatial extent")
    axes = pca_axes(centred, sign_rule)
    x_axis, y_axis = plane_axes(p, q)
    # Rotating into the PCA frame and projecting is one linear map per plane.
    to_u = np.ascontiguousarray(axes @ x_axis.T)
    to_v = np.ascontiguousarray(axes @ y_axis.T)
    n_planes, n_bins = p * q, t * l
    if n_planes * n_bins > 2**24:
        raise InputError(f"m2dp: p*q*t*l = {n_planes * n_bins} signature entries is more than "
                         f"the supported 2**24; use fewer planes or bins")
    counts = np.zeros(n_planes * n_bins, dtype=np.int64)
    centred32 = centred.astype(np.float32)
    for start in range(0, len(centred), _BLOCK):
        stop = start + _BLOCK
        code = fast_bins(centred[start:stop], to_u, to_v, t, l, max_rho, centred32[start:stop])
        counts += np.bincount(code, minlength=counts.size)
    return counts.reshape(n_planes, n_bins) / len(centred)


def descriptor_from_signatures(signatures: np.ndarray) -> np.ndarray:
    """``[u1; v1]`` of each ``(B, P, T)`` signature matrix, signed so ``sum(u1)+sum(v1) > 0``."""
    u, _, vh = np.linalg.svd(signatures, full_matrices=False)
    desc = np.concatenate([u[:, :, 0], vh[:, 0, :]], axis=1)
    sign = np.sign(desc.sum(axis=1, keepdims=True))
    return desc * np.where(sign == 0, 1.0, sign)


class M2DP(DescriptorExtractor):
    """M2DP global descriptor with the authors' MATLAB conventions (192-d by default)."""

    name: ClassVar[str] = "m2dp"
    summary: ClassVar[str] = "M2DP multi-view 2D projection descriptor (He et al., IROS 2016)"
    min_points: ClassVar[int] = 4  # MATLAB's pca returns fewer than 3 axes below this

    class Params(ComponentParams):
        """M2DP parameters; the defaults are the authors'."""

        p: int = Field(4, ge=1, le=64, description="azimuths of plane normals in [-pi/2, pi/2]")
        q: int = Field(16, ge=1, le=64, description="elevations of plane normals in [0, pi/2]")
        t: int = Field(16, ge=1, le=256, description="angle bins per plane")
        l: int = Field(8, ge=1, le=256,  # noqa: E741
                       description="radius bins; edges are squares of linspace(0, sqrt(max_rho))")
        sign_rule: SignRule = Field(
            "matlab", description="PCA axis signs: 'matlab' (the paper's code) or 'skew' "
                                  "(third-moment signs, rotation-invariant; beyond the paper)")

        @model_validator(mode="after")
        def _fits_float32_codes(self) -> M2DP.Params:
            if self.p * self.q * self.t * self.l > 2**24:
                raise ValueError(f"p*q*t*l = {self.p * self.q * self.t * self.l} signature "
                                 f"entries; at most 2**24 = {2**24} are supported")
            return self

    @property
    def dim(self) -> int:
        """``p*q + t*l``: 192 with the defaults."""
        prm = cast("M2DP.Params", self.params)
        return prm.p * prm.q + prm.t * prm.l

    def signature(self, cloud: np.ndarray) -> np.ndarray:
        """The signature matrix ``A`` of one cloud, for inspection."""
        prm = cast("M2DP.Params", self.params)
        return signature_matrix(cloud, prm.p, prm.q, prm.t, prm.l, prm.sign_rule)

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        sigs = []
        with single_threaded_blas():
            for i, cloud in enumerate(clouds):
                try:
                    sigs.append(self.signature(cloud))
                except InputError as exc:
                    raise InputError(f"cloud {i}: {exc}") from exc
            return descriptor_from_signatures(np.stack(sigs)).astype(np.float32)
