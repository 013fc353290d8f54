"""A slow, loop-based M2DP written step by step from the paper, for tests only.

He, Wang, Zhang, "M2DP: A Novel 3D Point Cloud Descriptor and Its Application in Loop Closure
Detection", IROS 2016, with the conventions of the authors' MATLAB code. It shares no code with
``seqlpd.descriptors.m2dp`` and takes other numerical routes on purpose: the PCA axes come from
an SVD of the centred points (not an eigendecomposition of their scatter matrix), each point is
rotated into the PCA frame and then projected plane by plane, bins are found by a linear scan
over the edges, and the leading singular pair comes from power iteration (not LAPACK's SVD).
"""

from __future__ import annotations

import math

import numpy as np


def reference_pca_axes(points: np.ndarray, sign_rule: str = "matlab") -> list[list[float]]:
    """Principal axes (three unit vectors, by decreasing variance) with the given sign rule."""
    n = len(points)
    mean = [sum(float(points[i, k]) for i in range(n)) / n for k in range(3)]
    centred = np.array([[float(points[i, k]) - mean[k] for k in range(3)] for i in range(n)])
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axes = []
    for row in vt:
        axis = [float(x) for x in row]
        # MATLAB pca: the entry of largest magnitude (first one on a tie) is made positive.
        big = max(range(3), key=lambda k: (abs(axis[k]), -k))
        sign = 1.0 if axis[big] >= 0 else -1.0
        if sign_rule == "skew":
            coords = [sum(c[k] * axis[k] for k in range(3)) for c in centred]
            third = sum(x**3 for x in coords)
            scale = sum(abs(x) ** 3 for x in coords)
            if abs(third) > 1e-9 * scale:
                sign = 1.0 if third > 0 else -1.0
        axes.append([sign * x for x in axis])
    return axes


def first_bin(value: float, edges: list[float]) -> int:
    """Index of the first bin whose upper edge exceeds ``value``; the last bin otherwise."""
    for i in range(len(edges) - 2):
        if value < edges[i + 1]:
            return i
    return len(edges) - 2


def reference_signature(points: np.ndarray, p: int = 4, q: int = 16, t: int = 16, l: int = 8,  # noqa: E741
                        sign_rule: str = "matlab") -> np.ndarray:
    """The ``(p*q, t*l)`` signature matrix, one point and one plane at a time."""
    n = len(points)
    mean = [sum(float(points[i, k]) for i in range(n)) / n for k in range(3)]
    axes = reference_pca_axes(points, sign_rule)
    # Step 1: centre, and rotate so that x, y, z are the 1st, 2nd and 3rd principal axes.
    rotated = []
    for i in range(n):
        c = [float(points[i, k]) - mean[k] for k in range(3)]
        rotated.append([sum(c[k] * axis[k] for k in range(3)) for axis in axes])
    max_rho = math.sqrt(max(x * x + y * y + z * z for x, y, z in rotated))
    theta_edges = [-math.pi + 2 * math.pi * i / t for i in range(t + 1)]
    rho_edges = [(math.sqrt(max_rho) * i / l) ** 2 for i in range(l + 1)]
    signature = np.zeros((p * q, t * l))
    row = 0
    for ia in range(p):
        azimuth = -math.pi / 2 + (math.pi * ia / (p - 1) if p > 1 else 0.0)
        for ie in range(q):
            elevation = math.pi / 2 * ie / (q - 1) if q > 1 else 0.0
            # Step 2: the plane's normal, its x axis (the global x axis projected onto the
            # plane, left unnormalised as in M2DP.m) and its y axis, normal x (x axis).
            nx = math.cos(elevation) * math.cos(azimuth)
            ny = math.cos(elevation) * math.sin(azimuth)
            nz = math.sin(elevation)
            h = nx
            ax, ay, az = 1.0 - h * nx, -h * ny, -h * nz
            bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
            counts = [0] * (t * l)
            for x, y, z in rotated:
                # + 0.0: an exact zero counts as +0, so the plane's origin has angle 0
                u = x * ax + y * ay + z * az + 0.0
                v = x * bx + y * by + z * bz + 0.0
                # Step 3: polar coordinates in the plane, then the bin of the point.
                angle_bin = first_bin(math.atan2(v, u), theta_edges)
                ring_bin = first_bin(math.hypot(u, v), rho_edges)
                counts[ring_bin * t + angle_bin] += 1
            signature[row] = [c / n for c in counts]
            row += 1
    return signature


def reference_descriptor(signature: np.ndarray, iterations: int = 5000) -> np.ndarray:
    """``[u1; v1]`` by power iteration from a positive start, so both come out non-negative."""
    a = np.asarray(signature, dtype=np.float64)
    u = np.ones(a.shape[0]) / math.sqrt(a.shape[0])
    for _ in range(iterations):
        nxt = a @ (a.T @ u)
        nxt /= math.sqrt(float(nxt @ nxt))
        done = float(np.max(np.abs(nxt - u))) < 1e-15
        u = nxt
        if done:
            break
    v = a.T @ u
    v /= math.sqrt(float(v @ v))
    return np.concatenate([u, v])
