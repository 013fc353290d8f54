"""Descriptors from another network as input: a ``.npy`` aligned with poses runs through
clustering, matching and evaluation; the nearest-neighbour coarse step bounds the sequence
search; bad files are clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.errors import ConfigError, DataError, InputError
from seqlpd.matching.nearest import nearest_candidates
from seqlpd.pipeline import Pipeline
from tests.synthetic import place_descriptors, route_with_loops

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real_kitti" / \
    "overlaptransformer"


def _write(folder: Path, n_lap: int = 80) -> Path:
    xy = route_with_loops(n_lap=n_lap, spacing=2.0)
    desc = place_descriptors(xy, dim=32, noise=0.1, scale=6.0)
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / "descriptors.npy", desc.astype(np.float32))
    poses = np.tile(np.eye(4), (len(xy), 1, 1))
    poses[:, :2, 3] = xy
    np.savetxt(folder / "poses.txt", poses[:, :3, :].reshape(len(xy), 12))
    return folder / "descriptors.npy"


def _cfg(path: Path, mode: str = "nearest") -> dict[str, object]:
    return {"name": "pre", "dataset": {"type": "descriptor_file", "params": {"path": str(path)}},
            "descriptor": {"type": "precomputed", "params": {"dim": 32}},
            "matcher": {"type": "seqslam", "params": {"ds": 5, "exclude_recent": 30,
                                                      "contrast_window": 0, "min_length": 3}},
            "search": {"mode": mode, "top_k": 20},
            "evaluation": {"min_gap_frames": 30},
            "runtime": {"progress": False, "plots": False}}


def test_precomputed_descriptors_run_through_the_pipeline(tmp_path: Path) -> None:
    path = _write(tmp_path / "seq")
    res = Pipeline.from_config(_cfg(path)).run()
    assert res.metrics["n_true_loops"] > 50 and res.metrics["max_f1"] > 0.8
    np.testing.assert_array_equal(res.descriptors, np.load(path))
    full = Pipeline.from_config(_cfg(path, "exhaustive")).run()
    assert abs(full.metrics["max_f1"] - res.metrics["max_f1"]) < 0.05


def test_nearest_candidates_respect_the_limit_and_spread() -> None:
    db = np.random.default_rng(0).normal(size=(100, 8)).astype(np.float32)
    c = nearest_candidates(db, db[10], limit=50, k=3, spread=1)
    assert c.max() < 50 and 10 in c and 9 in c and 11 in c and len(c) <= 9
    assert nearest_candidates(db, db[10], limit=0, k=3).size == 0


def test_bad_descriptor_files_are_named_errors(tmp_path: Path) -> None:
    path = _write(tmp_path / "seq")
    rows = np.loadtxt(path.parent / "poses.txt")
    np.savetxt(path.parent / "short.txt", rows[:-3])
    cfg = _cfg(path)
    cfg["dataset"] = {"type": "descriptor_file",
                      "params": {"path": str(path), "poses": str(path.parent / "short.txt")}}
    with pytest.raises(DataError, match=r"descriptors\.npy.*rows but .*short\.txt"):
        Pipeline.from_config(cfg).run()
    text = tmp_path / "not.npy"
    text.write_text("hello")
    with pytest.raises(DataError, match=r"not\.npy.*not a NumPy"):
        Pipeline.from_config({**cfg, "dataset": {"type": "descriptor_file",
                                                 "params": {"path": str(text)}}}).run()
    wrong_dim = {**_cfg(path), "descriptor": {"type": "precomputed", "params": {"dim": 64}}}
    with pytest.raises(InputError, match=r"params.dim is 64"):
        Pipeline.from_config(wrong_dim).run()
    with pytest.raises(ConfigError, match="unknown parameter"):
        Pipeline.from_config({**cfg, "descriptor": {"type": "precomputed",
                                                    "params": {"dims": 3}}})


@pytest.mark.parametrize("seq", ["05", "06"])
def test_real_overlaptransformer_sequence_matching_beats_single_frame(seq: str) -> None:
    if not (REAL / seq).is_dir():
        pytest.skip(f"real OverlapTransformer descriptors not found: {REAL / seq}")
    base = Path(__file__).resolve().parents[1] / "configs" / "real"
    single = Pipeline.from_config(base / f"kitti{seq}_overlaptransformer_single.yaml").run()
    seqm = Pipeline.from_config(base / f"kitti{seq}_overlaptransformer.yaml").run()
    s, q = single.metrics, seqm.metrics
    assert q["max_f1"] > s["max_f1"] and \
        q["recall_at_100_precision"] > s["recall_at_100_precision"]
