"""PointNetVLAD format: restricted pickles, float64 submaps and run folders."""

from __future__ import annotations

import collections
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from seqlpd.data.open import open_dataset
from seqlpd.data.pnv import PointNetVLADRun, load_pickle, read_pnv_bin
from seqlpd.errors import DataError


class _Evil:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (os.system, ("echo pwned",))


def test_pickle_of_builtins_loads(tmp_path: Path) -> None:
    obj = [{0: {"query": "a.bin", "northing": 1.5, 1: [2, 3]}}, {"s": {1, 2}, "t": (1, None)}]
    for proto in (0, 2, pickle.HIGHEST_PROTOCOL):
        (tmp_path / "ok.pickle").write_bytes(pickle.dumps(obj, protocol=proto))
        assert load_pickle(tmp_path / "ok.pickle") == obj


@pytest.mark.parametrize(("obj", "glob"), [(_Evil(), "posix.system"),
                                           (collections.OrderedDict(a=1),
                                            "collections.OrderedDict"),
                                           (np.zeros(3), "numpy")])
def test_pickle_with_other_globals_is_refused(tmp_path: Path, obj: object, glob: str) -> None:
    f = tmp_path / "bad.pickle"
    f.write_bytes(pickle.dumps(obj, protocol=2))
    with pytest.raises(DataError, match=rf"bad\.pickle: refused to unpickle global '{glob}"):
        load_pickle(f)


def test_truncated_pickle(tmp_path: Path) -> None:
    f = tmp_path / "cut.pickle"
    f.write_bytes(pickle.dumps(list(range(100)))[:-10])
    with pytest.raises(DataError, match=r"cut\.pickle: not a readable pickle"):
        load_pickle(f)


def test_real_pnv_pickles_load() -> None:
    path = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxford_pnv"
    if not path.is_dir():
        pytest.skip(f"real data not found at {path}")
    db = load_pickle(path / "oxford_evaluation_database.pickle")
    assert len(db) == 23 and sum(len(r) for r in db) == 9492


def _run(root: Path, n: int = 3) -> Path:
    folder = root / "pointcloud_20m_10overlap"
    folder.mkdir(parents=True)
    rows = ["timestamp,northing,easting"]
    rng = np.random.default_rng(0)
    for i in range(n):
        stamp = 1400000000000000 + i * 1000000
        rng.uniform(-1, 1, size=(4096, 3)).astype("<f8").tofile(folder / f"{stamp}.bin")
        rows.append(f"{stamp},{5735000 + 10 * i}.5,{620000 + i}.25")
    (root / "pointcloud_locations_20m_10overlap.csv").write_text("\n".join(rows) + "\n")
    return root


def test_run_folder(tmp_path: Path) -> None:
    root = _run(tmp_path / "2014-05-19-13-20-57")
    ds = open_dataset(root)
    assert isinstance(ds, PointNetVLADRun) and len(ds) == 3
    f = ds[1]
    assert f.points.shape == (4096, 3) and f.points.dtype == np.float32
    assert f.timestamp == pytest.approx(1400000001.0)
    np.testing.assert_allclose(ds.positions[2], [5735020.5, 620002.25])


def test_submap_size_errors(tmp_path: Path) -> None:
    f = tmp_path / "s.bin"
    np.zeros((4000, 3)).tofile(f)
    with pytest.raises(DataError, match=r"s\.bin: a PointNetVLAD submap is 4096 x 3 float64.*"
                                        r"\(4000 points\)"):
        read_pnv_bin(f)
    f.write_bytes(b"\0" * 100)
    with pytest.raises(DataError, match=r"has 100$"):
        read_pnv_bin(f)


def test_run_folder_errors(tmp_path: Path) -> None:
    root = _run(tmp_path / "r")
    first = sorted((root / "pointcloud_20m_10overlap").iterdir())[0]
    first.unlink()
    with pytest.raises(DataError, match="1 of 3 listed submaps are missing"):
        PointNetVLADRun(path=str(root))
    (root / "pointcloud_locations_20m_10overlap.csv").write_text("t,n,e\n1,2,3\n")
    with pytest.raises(DataError, match="expected a header 'timestamp,northing,easting'"):
        PointNetVLADRun(path=str(root))
