"""Vectorised ray casting of a spinning LiDAR against the world's shapes.

Rays are laid out beam-major: ray ``b * ncols + c`` is beam ``b`` (elevations sorted
ascending) at azimuth column ``c``. Instead of testing every ray against every shape, each
shape near the sensor is projected to the azimuth columns and beams its bounding cylinder can
cover, and only those (ray, shape) pairs are intersected. That keeps a VLP-16 scan at a few
hundred thousand pair tests instead of tens of millions.
"""

from __future__ import annotations

import numpy as np

from seqlpd.sim.shapes import ShapeTable

_EPS = 1e-9


def candidate_pairs(table: ShapeTable, origin: np.ndarray, yaw: float, tilt: float,
                    elev: np.ndarray, ncols: int) -> tuple[np.ndarray, np.ndarray]:
    """(shape index, ray index) pairs whose rays may hit the shapes of ``table``.

    ``yaw`` is the sensor's heading in the world and ``tilt`` a bound on its roll/pitch (rad),
    used to widen the azimuth and elevation windows so that no hit is lost.
    """
    n = len(table)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    cx, cy = table.col("cx"), table.col("cy")
    rb = table.radius() + 0.05
    dx, dy = cx - origin[0], cy - origin[1]
    d = np.hypot(dx, dy)
    daz = 2 * np.pi / ncols
    emax = float(np.max(np.abs(elev)))
    pad_az = tilt * np.tan(emax) + 2 * daz
    inside = d <= rb
    half = np.where(inside, np.pi, np.arcsin(np.clip(rb / np.maximum(d, _EPS), 0, 1)) + pad_az)
    az = np.arctan2(dy, dx) - yaw
    c_lo = np.floor((az - half) / daz).astype(np.int64)
    c_hi = np.ceil((az + half) / daz).astype(np.int64)
    ncol = np.minimum(c_hi - c_lo + 1, ncols)
    c_lo = np.where(ncol >= ncols, 0, c_lo)

    z0, z1 = table.zrange()
    zlo, zhi = z0 - origin[2], z1 - origin[2]
    dmin = np.maximum(d - rb, 0.05)
    dmax = d + rb
    e_hi = np.arctan2(zhi, np.where(zhi > 0, dmin, dmax)) + tilt + 1e-3
    e_lo = np.arctan2(zlo, np.where(zlo > 0, dmax, dmin)) - tilt - 1e-3
    b_lo = np.searchsorted(elev, e_lo, side="left")
    b_hi = np.searchsorted(elev, e_hi, side="right")
    nb = np.maximum(b_hi - b_lo, 0)
    counts = ncol * nb
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    shape_of = np.repeat(np.arange(n), counts)
    starts = np.cumsum(counts) - counts
    k = np.arange(total) - np.repeat(starts, counts)
    nbs = nb[shape_of]
    col = (c_lo[shape_of] + k // nbs) % ncols
    beam = b_lo[shape_of] + k % nbs
    return shape_of, beam * ncols + col


def hit_boxes(t: ShapeTable, o: np.ndarray, d: np.ndarray,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance (inf on a miss) and |cos incidence| for rays ``d`` against boxes ``t``."""
    yaw = t.col("yaw")
    c, s = np.cos(yaw), np.sin(yaw)
    px, py = o[0] - t.col("cx"), o[1] - t.col("cy")
    lo_x, lo_y = c * px + s * py, -s * px + c * py
    ld_x, ld_y = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    hx, hy = t.col("hx"), t.col("hy")
    zc = 0.5 * (t.col("z0") + t.col("z1"))
    hz = 0.5 * (t.col("z1") - t.col("z0"))
    lo_z, ld_z = o[2] - zc, d[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tn, tf, cos = [], [], []
        for lo, ld, h in ((lo_x, ld_x, hx), (lo_y, ld_y, hy), (lo_z, ld_z, hz)):
            inv = 1.0 / np.where(np.abs(ld) < _EPS, _EPS, ld)
            a1, a2 = (-h - lo) * inv, (h - lo) * inv
            tn.append(np.minimum(a1, a2))
            tf.append(np.maximum(a1, a2))
            cos.append(np.abs(ld))
    tn_all = np.stack(tn)
    axis = np.argmax(tn_all, axis=0)
    t_near = np.take_along_axis(tn_all, axis[None], 0)[0]
    t_far = np.minimum(np.minimum(tf[0], tf[1]), tf[2])
    hit = (t_near <= t_far) & (t_near > 0)
    porosity = t.col("porosity")
    if np.any(porosity > 0):
        hit &= rng.random(len(porosity)) >= porosity
    cosi = np.take_along_axis(np.stack(cos), axis[None], 0)[0]
    return np.where(hit, t_near, np.inf), cosi


def hit_cylinders(t: ShapeTable, o: np.ndarray,
                  d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance and |cos incidence| for rays against vertical cylinders (no caps)."""
    px, py = o[0] - t.col("cx"), o[1] - t.col("cy")
    r = t.col("r")
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (px * d[:, 0] + py * d[:, 1])
    c = px * px + py * py - r * r
    disc = b * b - 4 * a * c
    ok = (disc >= 0) & (a > _EPS)
    sq = np.sqrt(np.maximum(disc, 0))
    tt = (-b - sq) / (2 * np.maximum(a, _EPS))
    z = o[2] + tt * d[:, 2]
    ok &= (tt > 0) & (z >= t.col("z0")) & (z <= t.col("z1"))
    nx = (px + tt * d[:, 0]) / r
    ny = (py + tt * d[:, 1]) / r
    cosi = np.abs(nx * d[:, 0] + ny * d[:, 1])
    return np.where(ok, tt, np.inf), cosi


def hit_ellipsoids(t: ShapeTable, o: np.ndarray, d: np.ndarray,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance and |cos| for rays against ellipsoids.

    Foliage (``porosity`` = density > 0) returns from a random depth inside the crown, drawn
    from an exponential law, and lets the ray through when that depth exceeds the chord.
    """
    a, bz = t.col("a"), t.col("b")
    px, py, pz = (o[0] - t.col("cx")) / a, (o[1] - t.col("cy")) / a, (o[2] - t.col("cz")) / bz
    qx, qy, qz = d[:, 0] / a, d[:, 1] / a, d[:, 2] / bz
    qa = qx * qx + qy * qy + qz * qz
    qb = 2 * (px * qx + py * qy + pz * qz)
    qc = px * px + py * py + pz * pz - 1
    disc = qb * qb - 4 * qa * qc
    sq = np.sqrt(np.maximum(disc, 0))
    t_in = (-qb - sq) / (2 * qa)
    t_out = (-qb + sq) / (2 * qa)
    density = t.col("porosity")
    depth = np.zeros_like(t_in)
    leafy = density > 0
    if np.any(leafy):
        depth[leafy] = rng.exponential(1.0, int(leafy.sum())) / density[leafy]
    t_in = np.maximum(t_in, 0) + depth
    ok = (disc >= 0) & (t_out > 0) & (t_in < t_out)
    gx = (px + t_in * qx) / a
    gy = (py + t_in * qy) / a
    gz = (pz + t_in * qz) / bz
    gn = np.sqrt(gx * gx + gy * gy + gz * gz) + _EPS
    cosi = np.abs(gx * d[:, 0] + gy * d[:, 1] + gz * d[:, 2]) / gn
    return np.where(ok, t_in, np.inf), cosi


def cast_shapes(tables: list[ShapeTable], origin: np.ndarray, dirs: np.ndarray, yaw: float,
                tilt: float, elev: np.ndarray, ncols: int,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit distance (inf: none) and intensity factor refl*|cos| per ray.

    ``dirs`` are the world-frame unit directions of all ``len(elev) * ncols`` rays.
    """
    m = dirs.shape[0]
    t_best = np.full(m, np.inf)
    inten = np.zeros(m)
    all_t, all_ray, all_i = [], [], []
    for table in tables:
        if len(table) == 0:
            continue
        shape_idx, ray = candidate_pairs(table, origin, yaw, tilt, elev, ncols)
        if len(ray) == 0:
            continue
        sub = table.take(shape_idx)
        d = dirs[ray]
        if table.kind == "box":
            tt, cosi = hit_boxes(sub, origin, d, rng)
        elif table.kind == "cyl":
            tt, cosi = hit_cylinders(sub, origin, d)
        else:
            tt, cosi = hit_ellipsoids(sub, origin, d, rng)
        keep = np.isfinite(tt)
        all_t.append(tt[keep])
        all_ray.append(ray[keep])
        all_i.append(sub.col("refl")[keep] * cosi[keep])
    if not all_t:
        return t_best, inten
    tt = np.concatenate(all_t)
    ray = np.concatenate(all_ray)
    ii = np.concatenate(all_i)
    np.minimum.at(t_best, ray, tt)
    win = tt == t_best[ray]
    inten[ray[win]] = ii[win]
    return t_best, inten
