"""The simulated world and drives: demo loop structure, slopes, changes between visits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from seqlpd.errors import ConfigError
from seqlpd.sim.scene import build_scene
from seqlpd.sim.shapes import PARKED
from seqlpd.sim.world import unit_hash


def revisits(poses: np.ndarray, radius: float = 6.0, gap: int = 50) -> tuple[np.ndarray, ...]:
    """(query, match, heading difference in degrees) of frames near an earlier frame."""
    xy = poses[:, :2, 3]
    yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
    pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
    pairs = pairs[np.abs(pairs[:, 0] - pairs[:, 1]) > gap]
    dh = np.degrees(np.abs(np.angle(np.exp(1j * (yaw[pairs[:, 0]] - yaw[pairs[:, 1]])))))
    return pairs[:, 0], pairs[:, 1], dh


@pytest.fixture(scope="module")
def demo():  # type: ignore[no-untyped-def]
    return build_scene(0, 0, "demo")


def test_demo_route_has_same_and_reverse_revisits_and_a_lane_offset(demo) -> None:  # type: ignore[no-untyped-def]
    assert 500 <= len(demo) <= 700
    q, m, dh = revisits(demo.poses)
    same, rev = dh < 30, dh > 150
    assert same.sum() > 50, "no same-direction revisit"
    assert rev.sum() > 50, "no reverse revisit"
    # the same-direction revisit of the first road is one lane (3.2 m) further out
    xy = demo.poses[:, :2, 3]
    lateral = np.linalg.norm(xy[q[same]] - xy[m[same]], axis=1)
    assert np.median(lateral) > 2.0
    assert demo.visits.max() >= 1 and demo.visits[0] == 0


def test_poses_stand_on_the_terrain_and_follow_its_slope() -> None:
    sc = build_scene(0, 400)
    xy = sc.poses[:, :2, 3]
    ground = sc.world.terrain.height(xy[:, 0], xy[:, 1])
    np.testing.assert_allclose(sc.poses[:, 2, 3] - ground, 1.73, atol=1e-6)
    rot = sc.poses[:, :3, :3]
    np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(3), rot.shape),
                               atol=1e-9)
    # the forward axis climbs with the road: its z matches the height change per metre
    fwd_z = rot[:, 2, 0]
    grade = np.gradient(sc.poses[:, 2, 3]) / np.linalg.norm(np.gradient(xy, axis=0), axis=1)
    assert np.corrcoef(fwd_z, grade)[0, 1] > 0.9


def test_procedural_routes_have_tens_of_metres_of_relief() -> None:
    ranges = [build_scene(s, 1000).meta["height_range_m"] for s in (0, 1)]
    assert max(ranges) > 20.0


def test_world_is_deterministic_by_seed_and_differs_between_seeds() -> None:
    a, b, c = build_scene(4, 50), build_scene(4, 50), build_scene(5, 50)
    for kind in a.world.tables:
        np.testing.assert_array_equal(a.world.tables[kind].data, b.world.tables[kind].data)
    np.testing.assert_array_equal(a.render(3), b.render(3))
    assert a.world.tables["box"].data.shape != c.world.tables["box"].data.shape or not np.allclose(
        a.world.tables["box"].data, c.world.tables["box"].data)


def test_parked_cars_and_traffic_change_between_visits(demo) -> None:  # type: ignore[no-untyped-def]
    xy = demo.poses[0, :2, 3]
    first = demo.world.shapes_near(xy, 100.0, 0)
    later = demo.world.shapes_near(xy, 100.0, 1)
    boxes0 = next(t for t in first if t.kind == "box")
    boxes1 = next(t for t in later if t.kind == "box")
    cars0 = set(boxes0.col("oid")[boxes0.col("group") == PARKED])
    cars1 = set(boxes1.col("oid")[boxes1.col("group") == PARKED])
    assert cars0 and cars1 and cars0 != cars1
    # crowns of the changing trees are resized between visits
    ell0 = next(t for t in first if t.kind == "ell")
    ell1 = next(t for t in later if t.kind == "ell")
    common = np.intersect1d(ell0.col("oid"), ell1.col("oid"))
    a0 = ell0.col("a")[np.isin(ell0.col("oid"), common)]
    a1 = ell1.col("a")[np.isin(ell1.col("oid"), common)]
    assert np.any(np.abs(a0 - a1) > 0.05)
    # moving cars: the set seen at the start differs from the one at the same place later
    t0 = demo.traffic.shapes(0.0, xy, 100.0, demo.world.terrain)
    t1 = demo.traffic.shapes(40.0, xy, 100.0, demo.world.terrain)
    assert len(t0.data) != len(t1.data) or not np.allclose(t0.data, t1.data)


def test_repeated_facades_appear(demo) -> None:  # type: ignore[no-untyped-def]
    assert demo.meta["objects"]["template_stretch"] >= 2
    boxes = demo.world.tables["box"]
    dims = np.round(np.stack([boxes.col("hx"), boxes.col("hy")], 1), 6)
    _, counts = np.unique(dims, axis=0, return_counts=True)
    assert counts.max() >= 2  # the same building footprint stands in two places


def test_unit_hash_is_uniform_and_deterministic() -> None:
    ids = np.arange(20000)
    u = unit_hash(3, ids, 1)
    np.testing.assert_array_equal(u, unit_hash(3, ids, 1))
    assert u.min() >= 0 and u.max() < 1 and abs(u.mean() - 0.5) < 0.01


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ConfigError, match="route"):
        build_scene(0, 10, "spiral")
    with pytest.raises(ConfigError, match="frames"):
        build_scene(0, 0, "procedural")
    with pytest.raises(ConfigError, match="room for"):
        build_scene(0, 5000, "demo")
