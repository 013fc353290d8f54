"""One writer and several readers at once, with background re-clustering."""

from __future__ import annotations

import threading

import numpy as np

from tests.online_helpers import detector, stream


def test_one_writer_many_readers_with_background_clustering() -> None:
    xy, d = stream()
    det = detector(clusters=True, recluster="background", min_cluster_frames=60,
                   recluster_every=60, threshold=-0.3)
    errors: list[BaseException] = []
    seen: list[int] = []
    done = threading.Event()

    def reader(seed: int) -> None:
        rng = np.random.default_rng(seed)
        try:
            while not done.is_set():
                n = len(det)
                if n > 40:
                    j = int(rng.integers(0, n))
                    for c in det.query(descriptor=d[j]):
                        assert 0 <= c.match < len(det)
                    seen.append(n)
        except BaseException as exc:  # surfaced in the main thread below
            errors.append(exc)

    threads = [threading.Thread(target=reader, args=(s,)) for s in range(3)]
    for t in threads:
        t.start()
    try:
        for i in range(len(d)):
            det.add_descriptor(d[i], timestamp=i * 0.1)
    finally:
        done.set()
        for t in threads:
            t.join(timeout=30)
    det.wait_for_clustering()
    det.close()
    assert not errors, errors[0]
    assert len(seen) > 10
    assert len(det) == len(d) and det.clusters is not None
    assert det.clusters.n_reclusterings >= 1  # the stream may outrun later jobs: never waits
    st = det.clusters.state
    assert st is not None and len(st.labels) == len(d)
    err = np.array([np.linalg.norm(xy[c.query] - xy[c.match]) for c in det.closures])
    assert len(err) > 50 and (err < 8).mean() > 0.9
