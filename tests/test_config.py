"""Pipeline YAML: extends, validation at every depth, and the error messages."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from seqlpd.config.loader import builtin_config_dir, load_config, merge
from seqlpd.errors import ConfigError

BASE = {
    "name": "base",
    "descriptor": {"type": "m2dp"},
    "clusterer": {"type": "kmeans_elbow", "params": {"k_max": 20}},
    "matcher": {"type": "seqslam", "params": {"ds": 10}},
}


def write(tmp_path: Path, name: str, data: dict) -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_builtin_configs_validate() -> None:
    names = sorted(p.name for p in builtin_config_dir().glob("*.yaml"))
    assert "demo.yaml" in names
    for name in names:
        cfg, resolved = load_config(name)
        assert resolved["descriptor"]["type"] == cfg.descriptor.type


def test_benchmark_configs_validate() -> None:
    """The configs docs/ cite from benchmarks/configs/ load (they extend the built-ins)."""
    folder = Path(__file__).resolve().parents[1] / "benchmarks" / "configs"
    paths = sorted(folder.glob("*.yaml"))
    assert paths
    for path in paths:
        cfg, resolved = load_config(path)
        assert resolved["name"] == cfg.name


def test_extends_overrides_only_what_differs(tmp_path: Path) -> None:
    write(tmp_path, "base.yaml", BASE)
    child = write(tmp_path, "child.yaml", {"extends": "base.yaml", "name": "child",
                                           "matcher": {"params": {"ds": 5}}})
    cfg, resolved = load_config(child)
    assert cfg.name == "child"
    assert resolved["matcher"] == {"type": "seqslam", "params": {"ds": 5}}
    assert resolved["clusterer"]["params"] == {"k_max": 20}


def test_changing_a_component_type_drops_the_old_params() -> None:
    merged = merge(BASE, {"matcher": {"type": "single_frame"}})
    assert merged["matcher"] == {"type": "single_frame"}


def test_misspelt_component_name_suggests_and_lists(tmp_path: Path) -> None:
    p = write(tmp_path, "bad.yaml", {**BASE, "matcher": {"type": "seqslamm"}})
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert str(p) in msg and "matcher.type" in msg
    assert "did you mean 'seqslam'" in msg
    assert "available:" in msg and "single_frame" in msg


def test_misspelt_nested_parameter_names_its_key_path(tmp_path: Path) -> None:
    p = write(tmp_path, "bad.yaml", {**BASE, "matcher": {"type": "seqslam",
                                                         "params": {"vmaxx": 1.3}}})
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert "matcher.params.vmaxx" in msg and "did you mean 'vmax'" in msg


def test_misspelt_top_level_and_section_keys(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"matchr.*did you mean 'matcher'"):
        load_config(write(tmp_path, "a.yaml", {**BASE, "matchr": {}}))
    with pytest.raises(ConfigError, match=r"search\.top_cluster.*did you mean 'top_clusters'"):
        load_config(write(tmp_path, "b.yaml", {**BASE, "search": {"top_cluster": 2}}))


@pytest.mark.parametrize("params, fragment", [
    ({"ds": -3}, "matcher.params.ds"),
    ({"ds": "ten"}, "matcher.params.ds"),
    ({"vmin": 1.4, "vmax": 1.1}, "vmin (1.4) must not exceed vmax (1.1)"),
])
def test_bad_parameter_values(tmp_path: Path, params: dict, fragment: str) -> None:
    p = write(tmp_path, "bad.yaml", {**BASE, "matcher": {"type": "seqslam", "params": params}})
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert fragment in str(e.value) and str(p) in str(e.value)


def test_missing_file_and_extends_cycle(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    write(tmp_path, "a.yaml", {"extends": "b.yaml"})
    write(tmp_path, "b.yaml", {"extends": "a.yaml"})
    with pytest.raises(ConfigError, match="cycle"):
        load_config(tmp_path / "a.yaml")


def test_yaml_never_executes_code(tmp_path: Path) -> None:
    p = tmp_path / "evil.yaml"
    p.write_text("name: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_config(p)


def test_coarse_to_fine_without_clusterer_is_rejected() -> None:
    data = {k: v for k, v in BASE.items() if k != "clusterer"}
    with pytest.raises(ConfigError, match="needs a 'clusterer'"):
        load_config(data)
    cfg, _ = load_config({**data, "search": {"mode": "exhaustive"}})
    assert cfg.clusterer is None
