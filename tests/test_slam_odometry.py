"""``seqlpd slam``'s odometry: KISS-ICP in a child process gives exactly the poses it gives
in this one, hands back poses in the order the scans went in, and raises the child's errors
here."""

from __future__ import annotations

import numpy as np
import pytest

from seqlpd.errors import InputError, SeqlpdError

pytest.importorskip("kiss_icp", reason="seqlpd slam needs KISS-ICP: pip install 'seqlpd[slam]'")

from seqlpd.slam.odometry import InlineOdometry, OdometryProcess, make_odometry


def _scans(n: int = 12) -> list[np.ndarray]:
    """A corridor of random walls and ground, seen from a sensor moving 1 m per scan."""
    rng = np.random.default_rng(3)
    world = np.r_[np.c_[rng.uniform(-60, 60, 4000), rng.choice([-8.0, 8.0], 4000),
                        rng.uniform(0, 4, 4000)],
                  np.c_[rng.uniform(-60, 60, (3000, 2)), np.zeros(3000)],
                  np.c_[rng.uniform(-60, 60, 600), rng.uniform(-8, 8, 600),
                        rng.uniform(0, 2, 600)]]
    return [np.c_[world - [i * 1.0, 0, 1.8], np.zeros(len(world))].astype(np.float32)
            for i in range(n)]


def _poses(odometry: InlineOdometry | OdometryProcess, scans: list[np.ndarray]) -> np.ndarray:
    out = []
    odometry.submit(scans[0])
    for i in range(len(scans)):
        pose = odometry.pose()  # the caller's loop: pose of i, then submit i + 1
        if i + 1 < len(scans):
            odometry.submit(scans[i + 1])
        out.append(pose)
    odometry.close()
    return np.stack(out)


def test_the_child_process_gives_the_inline_poses_exactly() -> None:
    scans = _scans()
    inline = _poses(make_odometry(process=False), scans)
    child = _poses(make_odometry(process=True), scans)
    np.testing.assert_array_equal(child, inline)
    # the sensor moves along +x by about 1 m per scan
    assert abs(inline[-1][0, 3] - (len(scans) - 1)) < 0.5, inline[-1]


def test_poses_equal_kiss_icps_own_pipeline_with_timestamps() -> None:
    # KissOdometry passes no per-point timestamps (deskewing is off, so KISS-ICP ignores
    # them); the poses must be the ones KISS-ICP's register_frame gives with them
    from seqlpd.slam.kiss import KissOdometry

    ours, theirs = KissOdometry(), KissOdometry()._icp
    for scan in _scans(6):
        xyz = scan[:, :3].astype(np.float64)
        theirs.register_frame(xyz, np.zeros(len(xyz)))
        np.testing.assert_array_equal(ours.register(scan), theirs.last_pose)


def test_poses_come_back_in_submission_order() -> None:
    scans = _scans(6)
    odometry = OdometryProcess()
    for s in scans:  # all queued before any is asked for
        odometry.submit(s)
    queued = np.stack([odometry.pose() for _ in scans])
    odometry.close()
    np.testing.assert_array_equal(queued, _poses(InlineOdometry(), scans))


@pytest.mark.parametrize("process", [True, False])
def test_a_scan_without_xyz_is_refused_before_it_is_registered(process: bool) -> None:
    odometry = make_odometry(process=process)
    try:
        with pytest.raises(InputError, match=r"\(N, >=3\) points, got shape \(10, 2\)"):
            odometry.submit(np.zeros((10, 2), np.float32))
        with pytest.raises(SeqlpdError, match="no scan submitted"):
            odometry.pose()
        odometry.submit(_scans(1)[0])  # the child is still in step
        assert odometry.pose().shape == (4, 4)
    finally:
        odometry.close()


def test_a_failing_child_is_raised_here_with_its_traceback() -> None:
    odometry = OdometryProcess()
    try:
        stdin = odometry._proc.stdin
        assert stdin is not None
        stdin.write(b"\x05\x00")  # half a header, then the end of input
        stdin.close()
        odometry._pending = 1
        with pytest.raises(SeqlpdError, match=r"(?s)exit status 1.*bytes short"):
            odometry.pose()
    finally:
        odometry.close()


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_odometry_threads_must_be_a_positive_integer(threads: object) -> None:
    with pytest.raises(InputError, match=rf"odometry threads must be an integer >= 1, got "
                                         rf"{threads!r}"):
        make_odometry(process=True, threads=threads)


@pytest.mark.parametrize(("key", "value", "message"), [
    ("max_points_per_voxel", 0, "odometry max_points_per_voxel must be an integer >= 1, got 0"),
    ("max_points_per_voxel", 2.5, "max_points_per_voxel must be an integer >= 1, got 2.5"),
    ("voxel_size", 0.0, "odometry voxel_size must be > 0 metres"),
    ("voxel_size", -1.0, "got -1.0")])
def test_odometry_map_settings_are_checked(key: str, value: object, message: str) -> None:
    with pytest.raises(InputError, match=message):
        make_odometry(process=True, **{key: value})


def test_a_coarser_map_still_registers_the_motion() -> None:
    scans = _scans()
    fine = _poses(make_odometry(process=False), scans)
    coarse = _poses(make_odometry(process=True, voxel_size=1.5, max_points_per_voxel=10), scans)
    assert not np.array_equal(coarse, fine)  # the settings reach KISS-ICP
    np.testing.assert_allclose(coarse[:, :3, 3], fine[:, :3, 3], atol=0.05)


def test_more_odometry_threads_register_the_same_motion() -> None:
    """Two threads sum in a timing-dependent order, so equality is to rounding, not bits."""
    scans = _scans()
    one = _poses(make_odometry(process=True), scans)
    two = _poses(make_odometry(process=True, threads=2), scans)
    np.testing.assert_allclose(two, one, atol=1e-6)


def test_a_float64_scan_travels_whole_and_the_heap_setting_changes_no_pose() -> None:
    # float32 scans go to the child as float32 (exact when widened); a float64 scan must
    # arrive unrounded, and keeping freed memory in the heap must not move a pose
    rng = np.random.default_rng(5)
    scans = [s.astype(np.float64) + rng.uniform(-1e-4, 1e-4, s.shape) for s in _scans(6)]
    inline = _poses(make_odometry(process=False), scans)
    np.testing.assert_array_equal(_poses(make_odometry(process=True), scans), inline)
    np.testing.assert_array_equal(
        _poses(make_odometry(process=True, retain_heap=False), scans), inline)
    rounded = _poses(make_odometry(process=False), [s.astype(np.float32) for s in scans])
    assert not np.array_equal(rounded, inline)  # the test would see a float32 trip


def test_the_worker_refuses_a_scan_of_unknown_width() -> None:
    import io

    from seqlpd.slam.odometry_worker import HEADER, serve

    bad = io.BytesIO(np.array([2, 2], HEADER).tobytes() + bytes(12))
    with pytest.raises(InputError, match="4 or 8 bytes, got 2"):
        serve({}, bad, io.BytesIO())
