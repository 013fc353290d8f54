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

``sign_rule="match"`` leaves the sign of the principal axis to match time. Axes 1 and 3 are
signed by the skew rule and axis 2 completes a right-handed frame (``a2 = a3 x a1``); the
descriptor holds two variants, that frame and the frame turned half a turn about axis 3 (axes
1 and 2 negated), ``2 * (p*q + t*l)`` floats. A rigid motion maps right-handed frames onto
right-handed frames, so two scans of one place give the same pair of variants, in some order,
whichever way each sensor faced and whether or not the skew rule could decide axis 1.
:meth:`M2DP.distance` takes the smaller L2 distance between one scan's first variant and
either variant of the other, and :meth:`M2DP.key` (the mean of the two, which the order does
not change) serves the nearest-neighbour coarse step. Mirror-image frames are not variants:
no revisit turns a scene into its mirror image, and each extra variant is one more chance for
a wrong place to match.

``sign_rule="matlab_match"``: MATLAB's frame and the same half turn, which is what MATLAB's
rule gives a scan taken facing the other way (its horizontal axes 1 and 2 turn with the
sensor); the distance and key are those of ``match``.

Speed: there is no Python loop over points. Points go through in blocks of ``_BLOCK``
points, projected onto all planes with one matrix product per axis. Bin indices are computed
in float32, in work arrays reused from block to block, and counted with one ``np.bincount``
per block over all planes. A (point, plane) pair whose float32 bin coordinate lies within
``_AMBIGUOUS`` of a bin edge, or whose projection lies within ``_SMALL_RHO * max_rho`` of the
plane's origin, is counted in a spare bin instead; these pairs (under 1% of them) are binned
again in float64 with the exact MATLAB rule, many blocks' worth at a time, and counted in
their true bins. The counts are therefore those of a float64 computation. BLAS is held to one
thread meanwhile (see :func:`single_threaded_blas`).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from seqlpd.core.component import Params as ComponentParams
from seqlpd.core.descriptor import DescriptorExtractor
from seqlpd.descriptors.scaling import unit_scaled
from seqlpd.descriptors.threads import single_threaded_blas
from seqlpd.errors import InputError

SignRule = Literal["matlab", "skew", "match", "matlab_match"]
VARIANT_RULES = ("match", "matlab_match")  # two frames each, resolved at match time
#: With ``sign_rule="match"``: the signs applied to PCA axes 1 and 2, in descriptor order.
MATCH_FLIPS = ((1.0, 1.0), (-1.0, -1.0))

_BLOCK = 1024  # points per block: the float32 work arrays for 64 planes stay in L2 cache
# float32 bins are trusted only farther than _AMBIGUOUS (in bin units) from an edge, and only
# where rho >= _SMALL_RHO * max_rho: there the float32 projection's rounding (about 5e-7 *
# max_rho) moves the angle by under 5e-4 of a bin.
_AMBIGUOUS = 1e-3
_SMALL_RHO = 5e-3
_PENDING = 1 << 16  # float64 re-binning waits for this many pairs
_SKEW_RTOL = 1e-9  # a third moment below this fraction of sum(|x|^3) counts as zero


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


class _BlockBinner:
    """Float32 bin codes of point blocks, reusing its work arrays from block to block.

    Codes are ``plane * t*l + ring * t + angle``. A (point, plane) pair that float32 cannot
    bin with certainty (near an edge, or so close to the plane's origin that the projection's
    rounding could move the angle across an edge) gets the code :attr:`trash`, one past the
    last bin, and is reported so that the caller can bin it again in float64.
    """

    def __init__(self, to_u: np.ndarray, to_v: np.ndarray, t: int, l: int,  # noqa: E741
                 max_rho: float, block: int) -> None:
        n_planes = to_u.shape[1]
        # Scaling both coordinates by scale**2 leaves the angle alone and makes
        # sqrt(sqrt(u**2 + v**2)) = l * sqrt(rho / max_rho), the ring coordinate.
        scale = l / np.sqrt(max_rho)
        self.to_u32 = (to_u * scale**2).astype(np.float32)
        self.to_v32 = (to_v * scale**2).astype(np.float32)
        self.trash = n_planes * t * l
        # The scalars, made once: numpy spends longer converting a Python float than on many
        # of the small in-place operations below.
        self._to_angle = np.float32(t / (2 * np.pi))
        # The angle coordinate t * theta / (2 pi) lies in [-t/2, t/2]; adding t/2 puts bin k at
        # [k, k+1). Its whole part joins the integer plane offsets, only an odd t's half stays.
        self._half_shift = np.float32(0.5) if t % 2 else None
        self._near = np.float32(l * np.sqrt(_SMALL_RHO))
        self._low = np.float32(_AMBIGUOUS)
        self._high = np.float32(1.0 - _AMBIGUOUS)
        self._t = np.float32(t)
        shape = (block, n_planes)
        # Full-size, not broadcast: adding a contiguous array is about twice as fast.
        self._offsets = np.broadcast_to(np.arange(n_planes, dtype=np.int32) * (t * l) + t // 2,
                                        shape).copy()
        self._f32 = [np.empty(shape, dtype=np.float32) for _ in range(4)]
        self._flags = [np.empty(shape, dtype=bool) for _ in range(2)]
        self._code = np.empty(shape, dtype=np.intp)

    def codes(self, b32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat codes of a float32 ``(n, 3)`` block (``n`` at most the block size) and the
        flat indices of the pairs left to float64, whose code is :attr:`trash`.

        The codes live in a work array that the next call overwrites.
        """
        n = len(b32)
        u, v, a, w = (buf[:n] for buf in self._f32)
        near, far = (buf[:n] for buf in self._flags)
        code = self._code[:n]
        np.matmul(b32, self.to_u32, out=u)
        np.matmul(b32, self.to_v32, out=v)
        # Bin coordinates c: bin k holds k <= c < k+1, so floor(c) is the bin and the fraction
        # c - floor(c) nears 0 or 1 at an edge. Values just outside the range (an angle of
        # exactly +-pi, a point at max_rho) are at an edge, so they always go to float64 and
        # never need clipping here.
        np.arctan2(v, u, out=a)
        a *= self._to_angle
        if self._half_shift is not None:
            a += self._half_shift
        u *= u
        v *= v
        u += v
        np.sqrt(u, out=u)
        np.sqrt(u, out=u)  # sqrt(rho): the ring edges are uniform in it
        np.less(u, self._near, out=near)
        np.floor(u, out=w)
        u -= w
        np.floor(a, out=v)
        a -= v
        # Bin numbers are small integers, exact in float32 (p*q*t*l <= 2**24 is checked upstream).
        w *= self._t
        w += v
        # float32 -> int32 -> intp: numpy converts float32 straight to int64 without SIMD.
        # The int32 codes reuse v, free by now, to keep the work arrays within L2 cache.
        code32 = v.view(np.int32)
        np.copyto(code32, w, casting="unsafe")
        np.minimum(a, u, out=w)
        np.maximum(a, u, out=a)
        np.less(w, self._low, out=far)
        near |= far
        np.greater(a, self._high, out=far)
        near |= far
        code32 += self._offsets[:n]
        np.copyto(code, code32)
        flat_code = code.reshape(-1)
        flat = np.flatnonzero(near)
        flat_code[flat] = self.trash
        return flat_code, flat


def _exact_codes(points: np.ndarray, flat: np.ndarray, to_u: np.ndarray, to_v: np.ndarray,
                 t: int, l: int, max_rho: float) -> np.ndarray:  # noqa: E741
    """Float64 codes of the (point, plane) pairs at flat indices ``point * planes + plane``."""
    rows, cols = np.divmod(flat, to_u.shape[1])
    x, y, z = (points[:, k][rows] for k in range(3))
    # (x*a + z*c) + y*b: the order np.einsum("ij,ji->i") sums in, spelt out because einsum
    # over gathered operands is several times slower; the same order keeps every bit.
    u = x * to_u[0][cols]
    u += z * to_u[2][cols]
    u += y * to_u[1][cols]
    v = x * to_v[0][cols]
    v += z * to_v[2][cols]
    v += y * to_v[1][cols]
    return exact_bins(u, v, *bin_edges(t, l, max_rho)) + cols * (t * l)


def fast_bins(block: np.ndarray, to_u: np.ndarray, to_v: np.ndarray, t: int, l: int,  # noqa: E741
              max_rho: float, block32: np.ndarray | None = None) -> np.ndarray:
    """Flat bin codes ``plane * t*l + ring * t + angle`` of a centred float64 ``(n, 3)`` block.

    ``to_u`` and ``to_v`` ``(3, planes)`` map points to in-plane coordinates; ``block32`` is
    the block as float32, when the caller already has it. The codes equal :func:`exact_bins`
    applied in float64: the work is done in float32, and the pairs that float32 cannot bin
    with certainty are binned again from the float64 coordinates.
    """
    b32 = block.astype(np.float32) if block32 is None else block32
    code, flat = _BlockBinner(to_u, to_v, t, l, max_rho, max(len(block), 1)).codes(b32)
    code = code.copy()
    if len(flat):
        code[flat] = _exact_codes(block, flat, to_u, to_v, t, l, max_rho)
    return code


def signature_matrix(points: np.ndarray, p: int = 4, q: int = 16, t: int = 16, l: int = 8,  # noqa: E741
                     sign_rule: SignRule = "matlab",
                     flips: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """The ``(p*q, t*l)`` M2DP signature matrix of one ``(N, >=3)`` cloud (counts / N);
    ``flips`` multiplies PCA axes 1 and 2 after the sign rule (``"match"``: the skew rule's
    axes 1 and 3 and the right-handed axis 2; ``"matlab_match"``: MATLAB's axes)."""
    # Tiny (denormal) or huge coordinates: rescaled exactly, before and after centring.
    xyz = unit_scaled(np.asarray(points, dtype=np.float64)[:, :3])
    centred = unit_scaled(xyz - xyz.mean(axis=0))
    max_rho = float(np.sqrt(np.max(np.einsum("ij,ij->i", centred, centred))))
    if not max_rho > 0.0:
        raise InputError(f"m2dp: all {len(xyz)} points of the cloud coincide; "
                         f"M2DP needs a cloud with spatial extent")
    base = {"match": "skew", "matlab_match": "matlab"}.get(sign_rule, sign_rule)
    axes = pca_axes(centred, base)  # type: ignore[arg-type]
    if sign_rule == "match":
        axes[:, 1] = np.cross(axes[:, 2], axes[:, 0])
    axes = axes * np.array([flips[0], flips[1], 1.0])
    x_axis, y_axis = plane_axes(p, q)
    # Rotating into the PCA frame and projecting is one linear map per plane.
    to_u = np.ascontiguousarray(axes @ x_axis.T)
    to_v = np.ascontiguousarray(axes @ y_axis.T)
    n_planes, n_bins = p * q, t * l
    if n_planes * n_bins > 2**24:
        raise InputError(f"m2dp: p*q*t*l = {n_planes * n_bins} signature entries is more than "
                         f"the supported 2**24; use fewer planes or bins")
    binner = _BlockBinner(to_u, to_v, t, l, max_rho, min(_BLOCK, len(centred)))
    counts = np.zeros(binner.trash + 1, dtype=np.int64)
    centred32 = centred.astype(np.float32)
    # The pairs left to float64 are binned together, a few blocks' worth at a time: one
    # vectorised pass over them costs far less than one per block.
    pending: list[np.ndarray] = []
    n_pending = 0
    for start in range(0, len(centred), _BLOCK):
        code, flat = binner.codes(centred32[start:start + _BLOCK])
        counts += np.bincount(code, minlength=counts.size)
        if len(flat):
            pending.append(flat + start * n_planes)
            n_pending += len(flat)
        if n_pending > _PENDING or (pending and start + _BLOCK >= len(centred)):
            redo = np.concatenate(pending)
            counts += np.bincount(_exact_codes(centred, redo, to_u, to_v, t, l, max_rho),
                                  minlength=counts.size)
            pending, n_pending = [], 0
    return counts[:-1].reshape(n_planes, n_bins) / len(centred)


def descriptor_from_signatures(signatures: np.ndarray) -> np.ndarray:
    """``[u1; v1]`` of each ``(B, P, T)`` signature matrix, signed so ``sum(u1)+sum(v1) > 0``."""
    u, _, vh = np.linalg.svd(signatures, full_matrices=False)
    desc = np.concatenate([u[:, :, 0], vh[:, 0, :]], axis=1)
    sign = np.sign(desc.sum(axis=1, keepdims=True))
    return desc * np.where(sign == 0, 1.0, sign)


class M2DPParams(ComponentParams):
    """M2DP parameters; the defaults are the authors'."""

    p: int = Field(4, ge=1, le=64, description="azimuths of plane normals in [-pi/2, pi/2]")
    q: int = Field(16, ge=1, le=64, description="elevations of plane normals in [0, pi/2]")
    # The float32 binning's fixed repair margins are verified exact up to 32 bins only;
    # more angle or radius bins would need margins that scale with them. These bounds also
    # keep p*q*t*l (at most 4M) well inside the 2**24 bin codes float32 counts exactly.
    t: int = Field(16, ge=1, le=32, description="angle bins per plane")
    l: int = Field(8, ge=1, le=32,  # noqa: E741
                   description="radius bins; edges are squares of linspace(0, sqrt(max_rho))")
    sign_rule: SignRule = Field(
        "matlab", description="PCA axis signs: 'matlab' (the paper's code), 'skew' (third-"
        "moment signs, rotation-invariant), or resolved at match time from two frames (2x the "
        "length and describe time): 'match' (the skew frame and its half turn about axis 3) "
        "or 'matlab_match' (MATLAB's frame and its half turn)")


class M2DP(DescriptorExtractor[M2DPParams]):
    """M2DP global descriptor with the authors' MATLAB conventions (192-d by default)."""

    name: ClassVar[str] = "m2dp"
    summary: ClassVar[str] = "M2DP multi-view 2D projection descriptor (He et al., IROS 2016)"
    min_points: ClassVar[int] = 4  # MATLAB's pca returns fewer than 3 axes below this

    @property
    def base_dim(self) -> int:
        """``p*q + t*l``, the length of one variant: 192 with the defaults."""
        prm = self.params
        return prm.p * prm.q + prm.t * prm.l

    @property
    def dim(self) -> int:
        """:attr:`base_dim`, or twice it with a variant rule (``match``, ``matlab_match``)."""
        return self.base_dim * self.variants

    @property
    def variants(self) -> int:
        """Sign variants per descriptor: 2 with a variant rule, else 1."""
        return len(MATCH_FLIPS) if self.params.sign_rule in VARIANT_RULES else 1

    def signature(self, cloud: np.ndarray, flips: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
        """The signature matrix ``A`` of one cloud, for inspection."""
        prm = self.params
        return signature_matrix(cloud, prm.p, prm.q, prm.t, prm.l, prm.sign_rule, flips)

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        flips = MATCH_FLIPS[:self.variants]
        sigs: list[np.ndarray] = []
        with single_threaded_blas():
            for i, cloud in enumerate(clouds):
                try:
                    sigs.extend(self.signature(cloud, f) for f in flips)
                except InputError as exc:
                    raise InputError(f"cloud {i}: {exc}") from exc
            desc = descriptor_from_signatures(np.stack(sigs)).astype(np.float32)
        return desc.reshape(len(clouds), self.dim)

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(M, dim) x (L, dim) -> (M, L)``: L2, or with a variant rule the smallest L2
        distance from the first variant of one descriptor to any variant of the other (both
        ways round, so it is symmetric)."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        if self.variants == 1:
            return super().distance(a, b)
        d, v = self.base_dim, self.variants
        av, bv = a.reshape(len(a), v, d), b.reshape(len(b), v, d)
        best = super().distance(av[:, 0], bv[:, 0])
        for k in range(1, v):
            best = np.minimum(best, super().distance(av[:, 0], bv[:, k]))
            best = np.minimum(best, super().distance(av[:, k], bv[:, 0]))
        return best

    @property
    def has_own_distance(self) -> bool:
        """True with a variant rule: matchers must take the sign-free distance."""
        return self.variants > 1

    def key(self, descriptors: np.ndarray) -> np.ndarray:
        """The mean of the sign variants (with a variant rule): the same for two scans of
        one place whichever way they faced; else the descriptor itself."""
        x = np.asarray(descriptors, dtype=np.float32)
        return x if self.variants == 1 else x.reshape(len(x), self.variants, -1).mean(axis=1)

    @property
    def has_key(self) -> bool:
        """True with a variant rule."""
        return self.variants > 1
