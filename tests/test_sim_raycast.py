"""Ray-casting kernels of the simulator against closed-form answers and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.errors import ConfigError
from seqlpd.sim.raycast import cast_shapes, hit_boxes, hit_cylinders, hit_ellipsoids
from seqlpd.sim.sensor import SENSORS, get_sensor, scan
from seqlpd.sim.shapes import ShapeBuilder
from seqlpd.sim.terrain import Terrain


def _flat_terrain(z: float = 0.0, slope: float = 0.0, size: float = 400.0) -> Terrain:
    n = int(size / 0.5) + 1
    xs = -size / 2 + np.arange(n) * 0.5
    h = np.tile(z + slope * xs, (n, 1)).astype(np.float32)
    return Terrain(-size / 2, -size / 2, 0.5, h, np.full((n, n), 100.0, np.float32), 8.5)


def _one(kind: str, **kw: float) -> object:
    b = ShapeBuilder()
    getattr(b, kind)(**kw)
    return b.tables()[{"box": "box", "cyl": "cyl", "ell": "ell"}[kind]]


def test_box_cylinder_ellipsoid_distances_are_exact() -> None:
    rng = np.random.default_rng(0)
    o = np.zeros(3)
    d = np.array([[1.0, 0.0, 0.0]])
    box = _one("box", cx=10, cy=0, hx=1, hy=2, yaw=0.3, z0=-1, z1=1, refl=0.5)
    t, cos = hit_boxes(box, o, d, rng)  # type: ignore[arg-type]
    # the face at local x = -1 of a box yawed 0.3 rad: 10 - 1/cos(0.3) along +x
    assert t[0] == pytest.approx(10 - 1 / np.cos(0.3), abs=1e-9)
    assert cos[0] == pytest.approx(np.cos(0.3), abs=1e-9)
    cyl = _one("cyl", cx=5, cy=0, r=0.5, z0=-1, z1=1, refl=0.5)
    assert hit_cylinders(cyl, o, d)[0][0] == pytest.approx(4.5)  # type: ignore[arg-type]
    up = np.array([[0.0, 0.0, 1.0]])
    assert np.isinf(hit_cylinders(cyl, o, up)[0][0])  # type: ignore[arg-type]
    ell = _one("ell", cx=0, cy=8, cz=0, a=2, b=1, refl=0.5)
    t, _ = hit_ellipsoids(ell, o, np.array([[0.0, 1.0, 0.0]]), rng)  # type: ignore[arg-type]
    assert t[0] == pytest.approx(6.0)
    t, _ = hit_ellipsoids(ell, np.array([0.0, 8.0, 5.0]), np.array([[0.0, 0.0, -1.0]]), rng)  # type: ignore[arg-type]
    assert t[0] == pytest.approx(4.0)


def test_culled_pairs_give_the_same_hits_as_brute_force() -> None:
    rng = np.random.default_rng(1)
    b = ShapeBuilder()
    for _ in range(60):
        b.box(*rng.uniform(-40, 40, 2), *rng.uniform(0.3, 6, 2), rng.uniform(0, 3),
              rng.uniform(-2, 0), rng.uniform(0.5, 15), 0.5)
        b.cyl(*rng.uniform(-40, 40, 2), rng.uniform(0.1, 0.5), -1.0, rng.uniform(1, 8), 0.5)
        b.ell(*rng.uniform(-40, 40, 2), rng.uniform(1, 6), rng.uniform(0.5, 3),
              rng.uniform(0.5, 3), 0.5)
    tables = list(b.tables().values())
    sensor = get_sensor("vlp16")
    dirs = sensor.directions()
    o = np.array([0.3, -0.2, 1.7])
    t_cull, _ = cast_shapes(tables, o, dirs, 0.0, 0.01, sensor.elevations(), sensor.ncols, rng)
    brute = np.full(len(dirs), np.inf)
    for tab in tables:
        for k in range(len(tab)):
            one = tab.take(np.full(len(dirs), k))
            if tab.kind == "box":
                t, _ = hit_boxes(one, o, dirs, rng)
            elif tab.kind == "cyl":
                t, _ = hit_cylinders(one, o, dirs)
            else:
                t, _ = hit_ellipsoids(one, o, dirs, rng)
            brute = np.minimum(brute, t)
    assert np.isfinite(brute).sum() > 5000
    np.testing.assert_array_equal(np.isfinite(t_cull), np.isfinite(brute))
    ok = np.isfinite(brute)
    np.testing.assert_allclose(t_cull[ok], brute[ok], rtol=1e-9)


def test_ground_hits_lie_on_a_sloped_plane() -> None:
    terrain = _flat_terrain(slope=0.08)
    sensor = get_sensor("vlp16")
    dirs = sensor.directions()
    o = np.array([0.0, 0.0, 1.73])
    t = terrain.cast(o, dirs, np.full(len(dirs), 100.0))
    hit = np.isfinite(t)
    p = o + dirs[hit] * t[hit, None]
    np.testing.assert_allclose(p[:, 2], 0.08 * p[:, 0], atol=2e-3)
    # beams at -7 deg and below reach the plane even looking downhill (-8% grade); the -1 deg
    # beam looking downhill never does, and looking uphill it does
    rings = hit.reshape(16, -1)
    assert rings[:5].all()
    assert not rings[7, 900] and rings[7, 0]


def test_vlp16_scan_has_16_rings_sensor_frame_float32() -> None:
    terrain = _flat_terrain()
    b = ShapeBuilder()
    walls = ((25, 0, 0.5, 26), (-25, 0, 0.5, 26), (0, 25, 26, 0.5), (0, -25, 26, 0.5))
    for cx, cy, hx, hy in walls:
        b.box(cx + 5.0, cy + 3.0, hx, hy, 0.0, -1.0, 30.0, 0.5)  # four walls around the sensor
    pose = np.eye(4)
    pose[:3, 3] = [5.0, 3.0, 1.73]
    pts = scan(SENSORS["vlp16"], pose, terrain, [b.tables()["box"]], np.random.default_rng(0))
    assert pts.dtype == np.float32 and pts.shape[1] == 4
    el = np.degrees(np.arctan2(pts[:, 2], np.hypot(pts[:, 0], pts[:, 1])))
    rings = np.unique(np.round(el[np.linalg.norm(pts[:, :3], axis=1) > 1.5]))
    assert set(range(-15, 16, 2)) <= set(int(r) for r in rings)
    # nearly every ray hits (ground or the enclosing walls): 28,800 rays less ~2% dropouts
    assert 0.95 * 28800 < len(pts) < 28800 + 60
    assert pts[:, 3].min() >= 0 and pts[:, 3].max() <= 1


def test_unknown_sensor_is_refused_with_the_choices() -> None:
    with pytest.raises(ConfigError, match="hdl64, vlp16"):
        get_sensor("vlp32")
