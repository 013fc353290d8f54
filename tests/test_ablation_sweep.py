"""Sweep files: schema, key-path validation, expansion with zip and exclude."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from seqlpd.ablation.sweep import load_sweep
from seqlpd.errors import ConfigError
from tests.ablation_helpers import small_sweep

DRIVE = Path("/nonexistent-drive")  # expansion never opens the dataset


def test_expands_product_with_labels() -> None:
    sweep = load_sweep(small_sweep(DRIVE))
    assert [r.name for r in sweep.runs] == [
        "drive__m2dp__single", "drive__m2dp__seqslam", "drive__m2dp_small__single",
        "drive__m2dp_small__seqslam"]
    run = sweep.runs[2]
    assert run.config["descriptor"] == {"type": "m2dp", "params": {"t": 8, "l": 4}}
    assert run.config["matcher"] == {"type": "single_frame", "params": {"exclude_recent": 10}}
    # a bare name gives a fresh block: the base seqslam params are kept, not leaked elsewhere
    assert sweep.runs[1].config["matcher"]["type"] == "seqslam"
    assert sweep.runs[1].axes == {"descriptor": "m2dp", "matcher": "seqslam"}
    assert len({r.config_hash for r in sweep.runs}) == 4


def test_zip_and_exclude() -> None:
    data = small_sweep(DRIVE, axes={"matcher.params.ds": [3, 5, 8],
                                    "matcher.params.vmin": [0.9, 0.8, 0.7],
                                    "matcher.params.vmax": [1.1, 1.2, 1.3],
                                    "search.top_clusters": [1, 2]},
                       zip=[["matcher.params.vmin", "matcher.params.vmax"]],
                       exclude=[{"matcher.params.ds": 8, "search.top_clusters": 2}])
    sweep = load_sweep(data)
    assert len(sweep.runs) == 3 * 3 * 2 - 3 and sweep.n_excluded == 3
    pairs = {(r.config["matcher"]["params"]["vmin"], r.config["matcher"]["params"]["vmax"])
             for r in sweep.runs}
    assert pairs == {(0.9, 1.1), (0.8, 1.2), (0.7, 1.3)}
    assert not any(r.config["matcher"]["params"]["ds"] == 8 and
                   r.config["search"]["top_clusters"] == 2 for r in sweep.runs)
    assert sweep.runs[0].name == "drive__ds3__vmin0.9__vmax1.1__top_clusters1"


def test_unknown_path_names_path_and_nearest() -> None:
    with pytest.raises(ConfigError) as exc:
        load_sweep(small_sweep(DRIVE, axes={"matcher.params.dss": [5, 10]}))
    msg = str(exc.value)
    assert "axes.matcher.params.dss" in msg and "nearest valid path: 'matcher.params.ds'" in msg


def test_param_of_other_type_is_rejected_per_run() -> None:
    data = small_sweep(DRIVE)
    data["axes"]["matcher.params.ds"] = [5]
    with pytest.raises(ConfigError, match=r"drive__m2dp__single__ds5.*ds.*exclude rule"):
        load_sweep(data)
    data["exclude"] = [{"matcher": "single"}]
    assert len(load_sweep(data).runs) == 2


@pytest.mark.parametrize("over, match", [
    ({"zip": [["matcher", "nope"]]}, r"zip\.0.*'nope' is not an axis"),
    ({"exclude": [{"descriptr": "m2dp"}]}, r"exclude\.0.*did you mean 'descriptor'"),
    ({"axes": {"descriptor": ["m2dpp"]}}, r"descriptor\.type.*did you mean 'm2dp'"),
    ({"axes": {"matcher.params.ds": []}}, r"at least one value"),
    ({"datasets": [{"label": "x"}]}, r"datasets\.0.*needs 'type'"),
    ({"axs": {}}, r"axs.*did you mean 'axes'"),
    ({"exclude": [{"matcher": ["single", "seqslam"]}]}, r"every combination is excluded"),
])
def test_bad_sweeps(over: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_sweep(small_sweep(DRIVE, **over))


def test_zip_lengths_must_match() -> None:
    data = small_sweep(DRIVE, axes={"matcher.params.ds": [3, 5], "matcher.params.vmin": [0.9]},
                       zip=[["matcher.params.ds", "matcher.params.vmin"]])
    with pytest.raises(ConfigError, match="equally long"):
        load_sweep(data)


def test_shipped_sweeps_expand() -> None:
    root = Path(__file__).resolve().parents[1] / "configs" / "ablations"
    paper = load_sweep(root / "paper_table1.yaml")
    assert len(paper.runs) == 12 and len(paper.datasets) == 2
    assert {r.axes["descriptor"] for r in paper.runs} == {"m2dp", "pointnetvlad", "lpd_light"}
    params = load_sweep(root / "matcher_params.yaml")
    assert len(params.runs) == 27


@pytest.mark.parametrize("folder", ["configs/ablations", "benchmarks/configs/ablations"])
def test_every_sweep_in_the_repository_loads(folder: str) -> None:
    """The sweeps docs/ and the CHANGELOG cite expand (their base files and axes resolve)."""
    paths = sorted((Path(__file__).resolve().parents[1] / folder).glob("*.yaml"))
    assert paths
    for path in paths:
        assert load_sweep(path).runs, path


def test_base_file_with_extends(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    data = small_sweep(DRIVE)
    data["base"] = str(root / "m2dp_single_frame.yaml")
    data["axes"] = {"matcher.params.exclude_recent": [20, 40]}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    sweep = load_sweep(f)
    assert [r.config["matcher"]["params"]["exclude_recent"] for r in sweep.runs] == [20, 40]
    assert all(r.config["search"]["mode"] == "exhaustive" for r in sweep.runs)
