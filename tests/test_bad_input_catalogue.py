"""A catalogue of bad inputs, one table per kind: non-finite descriptors, non-rigid poses,
hostile YAML configs, ground-truth options, foreign map files, plugins that raise or exit at
import, malformed scan files, broken checkpoints, CLI outputs and odd timestamps.

Every row asserts three things: the error is a :class:`~seqlpd.errors.SeqlpdError` subclass
(or, through the CLI, exit status 2 with a one-line ``error:`` message), its message names the
offending file, key or value, and nothing was written or changed: the test's whole folder (it
is also the working directory) is the same, path for path and byte for byte, before and after,
and a detector or pose graph holds the same state.
"""

from __future__ import annotations

import os
import sqlite3
import types
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from seqlpd.cli.main import app
from seqlpd.errors import ConfigError, DataError, InputError, RegistryError, SeqlpdError
from seqlpd.online import LoopDetector
from seqlpd.plugins import hookimpl
from tests._plugin_fakes import FakeDist, FakeEntryPoint, Histogram, plugin_module
from tests.online_helpers import DIM, as_tuples, detector, feed, stream

Snapshot = dict[str, bytes | None]


# ---- helpers ---------------------------------------------------------------------------------
def snapshot(root: Path) -> Snapshot:
    """Every path under ``root`` with its bytes (None for a folder)."""
    out: Snapshot = {}
    for p in sorted(root.rglob("*")):
        key = p.relative_to(root).as_posix()
        out[key] = None if p.is_dir() and not p.is_symlink() else p.read_bytes()
    return out


def assert_same(before: Snapshot, after: Snapshot) -> None:
    """The folder did not change: no path added or removed, no file's bytes changed."""
    added = sorted(set(after) - set(before))
    removed = sorted(set(before) - set(after))
    changed = sorted(k for k in set(before) & set(after) if before[k] != after[k])
    assert not (added or removed or changed), \
        f"the folder changed: added {added}, removed {removed}, changed {changed}"


def expect_error(root: Path, kind: type[SeqlpdError], names: tuple[str, ...],
                 call: Callable[[], object]) -> SeqlpdError:
    """``call()`` raises ``kind`` whose message holds every string of ``names``, and the
    folder ``root`` is unchanged."""
    before = snapshot(root)
    with pytest.raises(kind) as info:
        call()
    msg = str(info.value)
    for name in names:
        assert name in msg, f"{name!r} not in the message: {msg}"
    assert_same(before, snapshot(root))
    return info.value


def expect_cli_error(root: Path, args: list[str], names: tuple[str, ...], *,
                     seqlpd_error: bool = True) -> str:
    """``seqlpd ARGS`` exits with status 2 and a message holding every string of ``names``,
    leaving ``root`` unchanged. ``seqlpd_error``: the one-line ``error:`` of a SeqlpdError
    (not a usage error of the command line parser)."""
    before = snapshot(root)
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, f"exit {res.exit_code}: {res.output} {res.exception!r}"
    assert isinstance(res.exception, SystemExit), repr(res.exception)
    if seqlpd_error:
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    for name in names:
        assert name in res.output, f"{name!r} not in the output: {res.output}"
    assert_same(before, snapshot(root))
    return res.output


def detector_state(det: LoopDetector) -> tuple[Any, ...]:
    """Everything a rejected input must leave as it was."""
    snap = det.snapshot()
    entries = [(e.frame, e.timestamp, np.asarray(e.descriptor).tobytes(),
                None if e.pose is None else np.asarray(e.pose).tobytes(),
                None if e.points is None else np.asarray(e.points).tobytes())
               for e in snap.entries]
    return (len(det), dict(vars(det.stats)), as_tuples(det.closures), snap.last_timestamp,
            entries)


@pytest.fixture()
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The test's folder, also the working directory (so a stray relative write shows)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture(scope="module")
def descriptors() -> np.ndarray:
    return stream(n_lap=10)[1]


@pytest.fixture()
def fed(descriptors: np.ndarray) -> LoopDetector:
    """A detector holding 6 frames with timestamps 0.0 .. 0.5 and poses."""
    det = detector()
    for i in range(6):
        pose = np.eye(4)
        pose[0, 3] = float(i)
        det.add_descriptor(descriptors[i], timestamp=0.1 * i, pose=pose)
    return det


def _points(n: int = 300, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(n, 3)).astype(np.float32) * 10


# ---- 1. non-finite descriptors ---------------------------------------------------------------
class _BadValues(Histogram):
    """A plugin descriptor that returns a bad value at one place of its output."""

    name: ClassVar[str] = "fake_bad_values"
    value: ClassVar[float] = np.nan
    cloud: ClassVar[int] = 0
    dtype: ClassVar[str] = "float32"

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        out = np.asarray(super()._describe(clouds), dtype=self.dtype)
        out[self.cloud, 3] = self.value
        return out


def _bad_plugin(value: float, cloud: int = 0, dtype: str = "float32") -> type[_BadValues]:
    return type("BadPlugin", (_BadValues,), {"value": value, "cloud": cloud, "dtype": dtype})


PLUGIN_OUTPUTS = {
    "nan_in_cloud_0": (_bad_plugin(np.nan), 1, "cloud 0"),
    "plus_inf_in_cloud_0": (_bad_plugin(np.inf), 1, "cloud 0"),
    "minus_inf_in_cloud_1_of_2": (_bad_plugin(-np.inf, cloud=1), 2, "cloud 1"),
    "nan_in_cloud_2_of_3": (_bad_plugin(np.nan, cloud=2), 3, "cloud 2"),
    "float64_1e39_overflows_float32": (_bad_plugin(1e39, dtype="float64"), 1, "cloud 0"),
}


@pytest.mark.parametrize("case", list(PLUGIN_OUTPUTS))
def test_a_plugin_descriptor_returning_nan_or_inf_is_an_input_error_naming_it(
        work: Path, case: str) -> None:
    cls, batch, where = PLUGIN_OUTPUTS[case]
    extractor = cls(bins=8)
    clouds = [_points(seed=i) for i in range(batch)]
    with np.errstate(over="ignore"):
        expect_error(work, InputError, ("descriptor 'fake_bad_values'", "NaN or inf", where),
                     lambda: extractor.describe(clouds))


def test_a_plugin_returning_nan_through_the_detector_leaves_the_map(work: Path) -> None:
    from seqlpd.plugins.registry import build

    det = LoopDetector(_bad_plugin(np.nan)(bins=8), build("matcher", "single_frame"))
    good = LoopDetector(Histogram(bins=8), build("matcher", "single_frame"))
    good.add(_points(), timestamp=0.0)
    state = detector_state(det)
    expect_error(work, InputError, ("descriptor 'fake_bad_values'", "NaN or inf"),
                 lambda: det.add(_points(), timestamp=1.0))
    assert detector_state(det) == state and len(det) == 0 and len(good) == 1


class _Crashing(Histogram):
    """A plugin descriptor whose backend raises (a bug, not bad input)."""

    name: ClassVar[str] = "fake_crashing"
    error: ClassVar[Exception] = RuntimeError("backend crashed")

    def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
        raise self.error


@pytest.mark.parametrize("error", [RuntimeError("backend crashed"), IndexError("index 9"),
                                   ZeroDivisionError("division by zero")],
                         ids=lambda e: type(e).__name__)
def test_a_plugin_descriptor_that_raises_is_a_component_error_naming_it(
        work: Path, error: Exception) -> None:
    from seqlpd.errors import ComponentError
    from seqlpd.plugins.registry import build

    cls = type("Crashing", (_Crashing,), {"error": error})
    det = LoopDetector(cls(bins=8), build("matcher", "single_frame"))
    state = detector_state(det)
    expect_error(work, ComponentError, ("descriptor 'fake_crashing'", type(error).__name__,
                                        str(error)), lambda: det.add(_points(), timestamp=1.0))
    assert detector_state(det) == state


def _with(value: float, at: int = 0) -> np.ndarray:
    d = np.linspace(0.1, 1.0, DIM).astype(np.float32)
    d[at] = value
    return d


BAD_DESCRIPTORS: dict[str, tuple[Any, str]] = {
    "nan_first": (_with(np.nan), "NaN or inf"),
    "nan_last": (_with(np.nan, at=DIM - 1), "NaN or inf"),
    "plus_inf": (_with(np.inf, at=10), "NaN or inf"),
    "minus_inf": (_with(-np.inf, at=20), "NaN or inf"),
    "all_nan": (np.full(DIM, np.nan, np.float32), "NaN or inf"),
    "float64_1e300_overflows_float32": (np.full(DIM, 1e300), "NaN or inf"),
    "length_63": (np.zeros(DIM - 1, np.float32), "shape (63,)"),
    "length_65": (np.zeros(DIM + 1, np.float32), "shape (65,)"),
    "length_0": (np.zeros(0, np.float32), "shape (0,)"),
    "scalar": (np.float32(1.0), "shape ()"),
    "two_rows_2x64": (np.zeros((2, DIM), np.float32), "shape (2, 64)"),
    "column_64x1": (np.zeros((DIM, 1), np.float32), "shape (64, 1)"),
    "object_dtype_of_none": (np.array([None] * DIM, dtype=object), "dtype object"),
    "object_dtype_of_numbers": (np.array([1.0] * DIM, dtype=object), "dtype object"),
    "complex": (np.ones(DIM, np.complex64), "dtype complex64"),
    "strings_of_numbers": (np.array(["1.0"] * DIM), "dtype <U3"),
    "booleans": (np.ones(DIM, bool), "dtype bool"),
    "datetime64": (np.zeros(DIM, "datetime64[s]"), "dtype datetime64"),
    "ragged_list": ([[1.0] * DIM, [1.0]], "not an array of numbers"),
    "dict": ({"x": 1.0}, "dtype object"),
}


@pytest.mark.parametrize("case", list(BAD_DESCRIPTORS))
def test_add_descriptor_refuses_bad_descriptors_and_keeps_the_map(
        work: Path, fed: LoopDetector, case: str) -> None:
    value, reason = BAD_DESCRIPTORS[case]
    state = detector_state(fed)
    with np.errstate(over="ignore"):
        expect_error(work, InputError, ("descriptor", reason),
                     lambda: fed.add_descriptor(value, timestamp=1.0))
    assert detector_state(fed) == state


# ---- 2. non-rigid poses ----------------------------------------------------------------------
def _pose(**kw: Any) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = [1.0, 2.0, 0.5]
    for k, v in kw.items():
        i, j = int(k[1]), int(k[2])
        t[i, j] = v
    return t


def _rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    t = _pose()
    t[:2, :2] = [[c, -s], [s, c]]
    return t


BAD_POSES: dict[str, tuple[np.ndarray, str]] = {
    "scale_1.01": (np.diag([1.01, 1.01, 1.01, 1.0]), "not rigid"),
    "anisotropic_scale_x2": (np.diag([2.0, 1.0, 1.0, 1.0]), "not rigid"),
    "shear_xz_0.2": (_pose(m02=0.2), "not rigid"),
    "reflection_x_det_minus_1": (np.diag([-1.0, 1.0, 1.0, 1.0]), "det R = -1"),
    "rotation_then_reflection": (_rz(30.0) @ np.diag([1.0, -1.0, 1.0, 1.0]), "det R = -1"),
    "bottom_row_0_0_1_1": (_pose(m32=1.0), "bottom row"),
    "bottom_row_projective_1e-3": (_pose(m30=1e-3), "bottom row"),
    "nan_translation": (_pose(m13=np.nan), "NaN or inf"),
    "inf_rotation": (_pose(m00=np.inf), "NaN or inf"),
    "shape_3x3": (np.eye(3), "shape (3, 3)"),
    "shape_2x4x4": (np.stack([np.eye(4)] * 2), "shape (2, 4, 4)"),
    "shape_4": (np.ones(4), "shape (4,)"),
}
#: what the KITTI reader says instead: it reads lines of 12 or 16 numbers
FILE_REASON = {"shape_3x3": "9 numbers", "shape_2x4x4": "32 numbers", "shape_4": "4 numbers",
               "nan_translation": "NaN or inf", "inf_rotation": "NaN or inf",
               "bottom_row_0_0_1_1": "bottom row", "bottom_row_projective_1e-3": "bottom row"}
POSE_ENTRIES = ("add", "add_descriptor", "query", "pose_graph.add_pose", "pose_graph.add_loop",
                "kitti_poses_file", "write_g2o.poses", "write_g2o.closure")


def _pose_line(t: np.ndarray) -> str:
    return " ".join(f"{v:.9g}" for v in t.ravel())


POSES_OF_OTHER_TYPES: dict[str, tuple[Any, str]] = {
    "complex": (np.eye(4, dtype=complex), "dtype complex128"),
    "booleans": (np.eye(4, dtype=bool), "dtype bool"),
    "strings": (np.eye(4).astype(str), "dtype <U"),
    "ragged_rows": ([[1.0, 0.0, 0.0, 0.0]] * 3 + [[0.0, 1.0]], "not an array of numbers"),
}


@pytest.mark.parametrize("case", list(POSES_OF_OTHER_TYPES))
def test_a_pose_that_is_not_real_numbers_is_refused_not_cast(
        work: Path, fed: LoopDetector, descriptors: np.ndarray, case: str) -> None:
    bad, reason = POSES_OF_OTHER_TYPES[case]
    state = detector_state(fed)
    expect_error(work, InputError, ("pose of frame 6", reason),
                 lambda: fed.add_descriptor(descriptors[6], timestamp=1.0, pose=bad))
    assert detector_state(fed) == state


@pytest.mark.parametrize("entry", POSE_ENTRIES)
@pytest.mark.parametrize("case", list(BAD_POSES))
def test_every_entry_point_taking_a_pose_refuses_a_non_rigid_one(
        work: Path, fed: LoopDetector, descriptors: np.ndarray, case: str, entry: str) -> None:
    bad, reason = BAD_POSES[case]
    if entry in ("add", "add_descriptor", "query"):
        state = detector_state(fed)
        call: Callable[[], object] = {
            "add": lambda: fed.add(_points(), timestamp=1.0, pose=bad),
            "add_descriptor": lambda: fed.add_descriptor(descriptors[6], timestamp=1.0,
                                                         pose=bad),
            "query": lambda: fed.query(descriptor=descriptors[6], timestamp=1.0, pose=bad),
        }[entry]
        what = "pose of the query" if entry == "query" else "pose of frame 6"
        expect_error(work, InputError, (what, reason), call)
        assert detector_state(fed) == state
    elif entry.startswith("pose_graph"):
        pytest.importorskip("gtsam")
        from seqlpd.slam.pose_graph import PoseGraph

        graph = PoseGraph()
        graph.add_pose(np.eye(4))
        graph.add_pose(_pose())
        before = (len(graph), graph.graph.size(), list(graph.loops), graph.poses.tobytes())
        if entry == "pose_graph.add_pose":
            expect_error(work, InputError, ("pose graph: keyframe 2", reason),
                         lambda: graph.add_pose(bad))
        else:
            expect_error(work, InputError, ("pose graph: loop 1->0", reason),
                         lambda: graph.add_loop(1, 0, bad))
        assert (len(graph), graph.graph.size(), list(graph.loops),
                graph.poses.tobytes()) == before
    elif entry == "kitti_poses_file":
        from seqlpd.data.poses import read_kitti_poses

        f = work / "poses.txt"
        f.write_text(f"{_pose_line(np.eye(4)[:3])}\n{_pose_line(bad)}\n")
        what = "pose 2" if "NaN" in FILE_REASON.get(case, "") else "line 2"
        expect_error(work, DataError, ("poses.txt", what, FILE_REASON.get(case, reason)),
                     lambda: read_kitti_poses(f))
    else:
        from seqlpd.export.g2o import write_g2o
        from seqlpd.types import Closure

        out = work / "graph.g2o"
        if entry == "write_g2o.poses":
            if bad.shape == (4, 4):
                poses, names = np.stack([np.eye(4), bad]), ("g2o poses: pose 1", reason)
            else:
                poses, names = bad[None], ("g2o poses", f"got shape {(1, *bad.shape)}")
            expect_error(work, InputError, names, lambda: write_g2o(out, [], poses))
        else:
            closure = Closure(5, 1, 0.9, True, relative_pose=bad)
            expect_error(work, InputError, ("closure 5->1", reason),
                         lambda: write_g2o(out, [closure], np.tile(np.eye(4), (6, 1, 1))))
        assert not out.exists()


# ---- 3. YAML configs -------------------------------------------------------------------------
BASE = "descriptor: {type: m2dp}\nmatcher: {type: single_frame}\nsearch: {mode: exhaustive}\n"


def _bomb(levels: int, width: int) -> str:
    lines = [f"l0: &l0 [{', '.join(['x'] * width)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def _cfg(text: str, **blocks: str) -> bytes:
    """BASE with some blocks replaced (flow style), plus ``text``."""
    lines = {ln.split(":")[0]: ln for ln in BASE.splitlines()}
    for key, value in blocks.items():
        lines[key] = f"{key}: {value}"
    return ("\n".join(lines.values()) + "\n" + text).encode()


BAD_CONFIGS: dict[str, tuple[bytes, tuple[str, ...]]] = {
    "alias_bomb_9x9_inside_params": (
        _cfg("", descriptor="{type: m2dp, params: {junk: *l8}}").replace(
            b"descriptor:", _bomb(9, 9).encode() + b"descriptor:"), ("more than 64 aliases",)),
    "alias_65_flat_references": (
        _cfg("extra: [" + ", ".join(["*d"] * 65) + "]\n", descriptor="&d {type: m2dp}"),
        ("more than 64 aliases",)),
    "duplicate_nested_param_ds": (
        _cfg("", matcher="{type: seqslam, params: {ds: 5, ds: 6}}"), ("duplicate key 'ds'",)),
    "duplicate_block_type": (
        _cfg("", descriptor="{type: m2dp, type: scancontext}"), ("duplicate key 'type'",)),
    "duplicate_key_block_style": (
        _cfg("runtime:\n  plots: false\n  plots: true\n"), ("duplicate key 'plots'",)),
    "utf16_with_bom": (BASE.encode("utf-16"), ("not UTF-8",)),
    "byte_0xff_in_a_comment": (b"# caf\xff\n" + BASE.encode(), ("not UTF-8", "byte 5")),
    "cp1252_quotes_in_name": (b"name: \x93demo\x94\n" + BASE.encode(), ("not UTF-8",)),
    "unknown_top_level_key": (_cfg("evalution: {radius: 3.0}\n"),
                              ("unknown key 'evalution'", "did you mean 'evaluation'")),
    "unknown_search_key": (_cfg("", search="{mode: exhaustive, top_cluster: 2}"),
                           ("search.top_cluster", "unknown key 'top_cluster'")),
    "unknown_online_key": (_cfg("online: {thresold: 0.5}\n"),
                           ("online.thresold", "did you mean 'threshold'")),
    "unknown_runtime_key": (_cfg("runtime: {plot: false}\n"), ("runtime.plot",)),
    "unknown_block_key": (_cfg("", descriptor="{type: m2dp, param: {p: 4}}"),
                          ("descriptor.param", "unknown key 'param'")),
    "unknown_descriptor_param": (_cfg("", descriptor="{type: m2dp, params: {pp: 4}}"),
                                 ("descriptor.params.pp", "unknown parameter 'pp'")),
    "unknown_matcher_param": (_cfg("", matcher="{type: seqslam, params: {dss: 5}}"),
                              ("matcher.params.dss", "did you mean 'ds'")),
    "dotted_type_descriptor_class": (
        _cfg("", descriptor="{type: seqlpd.descriptors.m2dp.M2DP}"),
        ("descriptor.type", "unknown descriptor 'seqlpd.descriptors.m2dp.M2DP'")),
    "dotted_type_matcher_os_system": (_cfg("", matcher="{type: os.system}"),
                                      ("matcher.type", "unknown matcher 'os.system'")),
    "entry_point_style_type": (_cfg("", descriptor="{type: 'seqlpd.descriptors.m2dp:M2DP'}"),
                               ("descriptor.type", "'seqlpd.descriptors.m2dp:M2DP'")),
    "dotted_type_clusterer_builtins_eval": (
        _cfg("clusterer: {type: builtins.eval}\n"),
        ("clusterer.type", "unknown clusterer 'builtins.eval'")),
    "yes_for_search_top_clusters": (_cfg("", search="{mode: exhaustive, top_clusters: yes}"),
                                    ("search.top_clusters", "boolean True")),
    "on_for_runtime_batch_size": (_cfg("runtime: {batch_size: on}\n"),
                                  ("runtime.batch_size", "boolean True")),
    "false_for_online_min_points": (_cfg("online: {min_points: false}\n"),
                                    ("online.min_points", "boolean False")),
    "true_for_m2dp_param_p": (_cfg("", descriptor="{type: m2dp, params: {p: true}}"),
                              ("descriptor.params.p", "boolean True")),
    "no_for_evaluation_min_gap_frames": (_cfg("evaluation: {min_gap_frames: no}\n"),
                                         ("evaluation.min_gap_frames", "boolean False")),
    "python_object_apply_open": (
        _cfg("runtime: !!python/object/apply:builtins.open ['pwned.txt', 'w']\n"),
        ("python/object/apply:builtins.open",)),
    "python_name_os_system": (_cfg("name: !!python/name:os.system ''\n"),
                              ("python/name:os.system",)),
    "python_object_new_ordered_dict": (
        _cfg("", search="!!python/object/new:collections.OrderedDict [[[mode, exhaustive]]]"),
        ("python/object/new:collections.OrderedDict",)),
    "python_tuple_for_top_k": (_cfg("", search="{mode: exhaustive, top_k: !!python/tuple [1]}"),
                               ("python/tuple",)),
}


@pytest.mark.parametrize("through", ["load_config", "cli_run"])
@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_hostile_or_wrong_yaml_configs_are_config_errors(work: Path, case: str,
                                                         through: str) -> None:
    from seqlpd.config.loader import load_config

    data, names = BAD_CONFIGS[case]
    cfg = work / f"{case}.yaml"
    cfg.write_bytes(data)
    if through == "load_config":
        expect_error(work, ConfigError, (cfg.name, *names), lambda: load_config(cfg))
    else:
        expect_cli_error(work, ["run", str(cfg), "--out", str(work / "results")],
                         (cfg.name, *names))


# ---- 4. ground truth -------------------------------------------------------------------------
def _poses_file(path: Path, n: int = 60, junk: dict[int, str] | None = None) -> Path:
    lines = [" ".join(f"{v:.6f}" for v in np.c_[np.eye(3), [i * 1.0, 0.0, 0.0]].ravel())
             for i in range(n)]
    for at, text in (junk or {}).items():
        lines.insert(at, text)
    path.write_text("\n".join(lines) + "\n")
    return path


GT_CASES: dict[str, tuple[list[str], dict[str, str], dict[int, str] | bytes | None,
                          tuple[str, ...]]] = {
    # name: (extra args, extra files, junk in the poses file, names in the message)
    "radius_nan": (["--radius", "nan"], {}, None, ("radius", "got nan")),
    "radius_negative": (["--radius", "-2"], {}, None, ("radius", "got -2.0")),
    "radius_inf": (["--radius", "inf"], {}, None, ("radius", "got inf")),
    "radius_minus_inf": (["--radius", "-inf"], {}, None, ("radius", "got -inf")),
    "radius_zero": (["--radius", "0"], {}, None, ("radius", "got 0.0")),
    "min_gap_frames_negative": (["--min-gap-frames", "-1"], {}, None,
                                ("min_gap_frames", "-1")),
    "min_gap_seconds_nan": (["--min-gap-seconds", "nan", "--times", "times.txt"],
                            {"times.txt": "".join(f"{0.1 * i}\n" for i in range(60))}, None,
                            ("min_gap_seconds", "got nan")),
    "min_gap_seconds_negative": (["--min-gap-seconds", "-3", "--times", "times.txt"],
                                 {"times.txt": "".join(f"{0.1 * i}\n" for i in range(60))},
                                 None, ("min_gap_seconds", "got -3.0")),
    "min_gap_seconds_without_times": (["--min-gap-seconds", "5"], {}, None,
                                      ("min_gap_seconds needs timestamps",)),
    "times_backwards_at_line_3": (["--times", "times.txt"],
                                  {"times.txt": "0.0\n0.2\n0.1\n" + "".join(
                                      f"{i}.0\n" for i in range(1, 58))}, None,
                                  ("times.txt", "backwards at line 3")),
    "times_with_nan": (["--times", "times.txt"],
                       {"times.txt": "0.0\nnan\n" + "".join(f"{i}.0\n" for i in range(1, 59))},
                       None, ("times.txt", "NaN or inf")),
    "times_not_numeric": (["--times", "times.txt"], {"times.txt": "0.0\nabc\n"}, None,
                          ("times.txt", "one number per line")),
    "times_count_mismatch": (["--times", "times.txt"], {"times.txt": "0.0\n0.1\n"}, None,
                             ("times.txt", "2 timestamps for 60 poses")),
    "poses_junk_words_line_3": ([], {}, {2: "hello world"}, ("poses.txt", "line 3",
                                                             "not numeric")),
    "poses_header_comment": ([], {}, {0: "# x y z"}, ("poses.txt", "line 1", "not numeric")),
    "poses_three_numbers_line_5": ([], {}, {4: "1 2 3"}, ("poses.txt", "line 5",
                                                          "has 3 numbers")),
    "poses_nan_pose": ([], {}, {1: " ".join(["nan"] * 12)}, ("poses.txt", "pose 2",
                                                             "NaN or inf")),
    "poses_scaled_pose": ([], {}, {1: "2 0 0 0 0 2 0 0 0 0 2 0"}, ("poses.txt", "line 2",
                                                                  "not rigid")),
    "poses_binary_bytes": ([], {}, b"\x00\xff\xfe junk\n", ("poses.txt", "not a text file")),
    "poses_empty_file": ([], {}, b"", ("poses.txt", "empty")),
}


@pytest.mark.parametrize("case", list(GT_CASES))
def test_ground_truth_refuses_bad_options_and_files(work: Path, case: str) -> None:
    args, files, junk, names = GT_CASES[case]
    poses = work / "poses.txt"
    if isinstance(junk, bytes):
        poses.write_bytes(junk)
    else:
        _poses_file(poses, junk=junk)
    for name, text in files.items():
        (work / name).write_text(text)
    args = [str(work / a) if a in files else a for a in args]
    expect_cli_error(work, ["gt", str(poses), "--out", str(work / "gt.csv"), *args], names)


# ---- 5. map files ----------------------------------------------------------------------------
def _foreign_sqlite(path: Path, kind: str) -> Path:
    with sqlite3.connect(path) as con:
        if kind == "wal":
            con.execute("PRAGMA journal_mode=WAL")
        if kind in ("tables", "wal"):
            con.execute("CREATE TABLE users (id INTEGER PRIMARY KEY, name TEXT)")
            con.execute("INSERT INTO users VALUES (1, 'ada')")
        else:  # the same table names as a seqlpd map, another application's marker
            con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            con.execute("CREATE TABLE entries (idx INTEGER PRIMARY KEY)")
            con.execute("CREATE TABLE arrays (name TEXT PRIMARY KEY)")
            con.execute("INSERT INTO meta VALUES ('kind', '\"someone else''s map\"')")
    con.close()
    return path


def _saved_map(path: Path, descriptors: np.ndarray) -> Path:
    det = detector()
    feed(det, descriptors, stop=12)
    det.save(path)
    return path


MAP_FILES: dict[str, tuple[str, str, tuple[str, ...]]] = {
    # name: (load or save, what the file is, names in the message)
    "load_sqlite_with_other_tables": ("load", "tables", ("other tables (users)",)),
    "load_meta_marked_by_another_app": ("load", "marker", ("does not mark it",)),
    "load_truncated_to_half": ("load", "half", ("not a readable detector database",)),
    "load_truncated_to_100_bytes": ("load", "100", ("not a readable detector database",)),
    "load_empty_file": ("load", "empty", ("an empty file",)),
    "load_text_file": ("load", "text", ("not a SQLite file",)),
    "load_random_bytes": ("load", "random", ("not a SQLite file",)),
    "load_directory": ("load", "dir", ("no such detector database",)),
    "load_wal_sqlite_of_another_app": ("load", "wal", ("WAL mode",)),
    "save_onto_sqlite_with_other_tables": ("save", "tables", ("other tables (users)",)),
    "save_onto_wal_sqlite_of_another_app": ("save", "wal", ("WAL mode",)),
    "save_onto_meta_marked_by_another_app": ("save", "marker", ("does not mark it",)),
    "save_onto_text_file": ("save", "text", ("not a SQLite file",)),
    "save_onto_random_bytes": ("save", "random", ("not a SQLite file",)),
    "save_onto_directory": ("save", "dir", ("could not save",)),
}


@pytest.mark.parametrize("case", list(MAP_FILES))
def test_map_files_that_are_not_seqlpd_maps_are_refused(
        work: Path, descriptors: np.ndarray, case: str) -> None:
    op, what, names = MAP_FILES[case]
    target = work / "target.map"
    if what in ("tables", "wal", "marker"):
        _foreign_sqlite(target, what)
    elif what in ("half", "100"):
        full = _saved_map(work / "good.map", descriptors).read_bytes()
        (work / "good.map").unlink()
        target.write_bytes(full[: len(full) // 2] if what == "half" else full[:100])
    elif what == "empty":
        target.write_bytes(b"")
    elif what == "text":
        target.write_text("this is my shopping list\neggs\n")
    elif what == "random":
        target.write_bytes(np.random.default_rng(0).bytes(8192))
    else:
        target.mkdir()
        (target / "keep.txt").write_text("keep")
    det = detector()
    feed(det, descriptors, stop=8)
    state = detector_state(det)
    call = (lambda: LoopDetector.load(target)) if op == "load" else (lambda: det.save(target))
    expect_error(work, DataError, ("target.map", *names), call)
    assert detector_state(det) == state


# ---- 6. plugins ------------------------------------------------------------------------------
IMPORT_FAILURES: dict[str, BaseException] = {
    "sys_exit_0": SystemExit(0),
    "sys_exit_message": SystemExit("plugin refuses to load"),
    "sys_exit_none": SystemExit(None),
    "runtime_error": RuntimeError("boom at import"),
    "syntax_error": SyntaxError("invalid syntax (plugin.py, line 3)"),
    "recursion_error": RecursionError("maximum recursion depth exceeded"),
    "attribute_error": AttributeError("module 'numpy' has no attribute 'float'"),
    "os_error_missing_library": OSError("libfoo.so.1: cannot open shared object file"),
}


@pytest.fixture()
def fake_entry_points(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[FakeEntryPoint]]:
    """Installed entry points replaced by fakes; the real registry comes back afterwards."""
    from seqlpd.plugins import manager
    from seqlpd.plugins.registry import get_registry

    eps: list[FakeEntryPoint] = []
    monkeypatch.setattr(manager, "_entry_points", lambda: list(eps))
    yield eps
    monkeypatch.undo()
    get_registry(reload=True)


@pytest.mark.parametrize("case", list(IMPORT_FAILURES))
def test_a_plugin_that_raises_or_exits_at_import_is_named_where_its_component_is_asked_for(
        work: Path, fake_entry_points: list[FakeEntryPoint], case: str) -> None:
    from seqlpd.plugins.manager import load_plugins
    from seqlpd.plugins.registry import registry_from_manager

    exc = IMPORT_FAILURES[case]
    fake_entry_points += [FakeEntryPoint(f"bad_{case}", exc, FakeDist(f"pkg-{case}", "0.2")),
                          FakeEntryPoint("good", plugin_module("good", Histogram),
                                         FakeDist("pkg-good"))]
    reg = registry_from_manager(*load_plugins(default_plugins=()))
    assert reg.names("descriptor") == ["fake_hist"]  # the good plugin still loads
    expect_error(work, RegistryError, (f"plugin 'bad_{case}' failed to load",
                                       type(exc).__name__),
                 lambda: reg.get("descriptor", "fake_from_bad"))


@pytest.mark.parametrize("case", ["sys_exit_message", "runtime_error"])
def test_a_plugin_whose_hook_raises_or_exits_is_listed_broken_and_the_others_load(
        work: Path, fake_entry_points: list[FakeEntryPoint], case: str) -> None:
    from seqlpd.plugins.manager import load_plugins
    from seqlpd.plugins.registry import registry_from_manager

    exc = IMPORT_FAILURES[case]
    mod = types.ModuleType(f"bad_{case}")

    @hookimpl
    def register_descriptors(register: Any) -> None:
        raise exc

    mod.register_descriptors = register_descriptors  # type: ignore[attr-defined]
    fake_entry_points += [FakeEntryPoint(f"bad_{case}", mod, FakeDist(f"pkg-{case}")),
                          FakeEntryPoint("good", plugin_module("good", Histogram),
                                         FakeDist("pkg-good"))]
    reg = registry_from_manager(*load_plugins(default_plugins=()))
    assert reg.names("descriptor") == ["fake_hist"]
    broken = {b.name: b.error for b in reg.broken}
    assert f"bad_{case}" in broken and "register_descriptors" in broken[f"bad_{case}"]
    assert not any(work.iterdir())


@pytest.mark.parametrize("case", ["sys_exit_message", "runtime_error"])
def test_a_run_needing_a_plugin_that_failed_at_import_exits_2_naming_it(
        work: Path, fake_entry_points: list[FakeEntryPoint], case: str) -> None:
    from seqlpd.plugins.registry import get_registry

    exc = IMPORT_FAILURES[case]
    fake_entry_points.append(FakeEntryPoint(f"bad_{case}", exc, FakeDist(f"pkg-{case}")))
    get_registry(reload=True)
    cfg = work / "cfg.yaml"
    cfg.write_bytes(_cfg("", descriptor="{type: fake_from_bad}"))
    expect_cli_error(work, ["run", str(cfg), "--out", str(work / "results")],
                     ("cfg.yaml", "descriptor.type", f"plugin 'bad_{case}' failed to load",
                      str(exc)))


# ---- 7. scan files ---------------------------------------------------------------------------
def _pcd_text(size: str = "4 4 4", count: str = "1 1 1", width: str = "2", points: str = "2",
              body: str = "1 2 3\n4 5 6\n") -> bytes:
    head = (f"VERSION .7\nFIELDS x y z\nSIZE {size}\nTYPE F F F\nCOUNT {count}\n"
            f"WIDTH {width}\nHEIGHT 1\n" + (f"POINTS {points}\n" if points else "")
            + "DATA ascii\n")
    return (head + body).encode()


def _ply_text(vertex: str = "2", props: str = "property float x\nproperty float y\n"
              "property float z\n", body: str = "1 2 3\n4 5 6\n") -> bytes:
    return (f"ply\nformat ascii 1.0\nelement vertex {vertex}\n{props}end_header\n"
            + body).encode()


def _npy(arr: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


SCAN_FILES: dict[str, tuple[str, bytes | None, tuple[str, ...]]] = {
    # name: (file name, bytes (None: a folder), names in the message besides the file)
    "pcd_size_4.5": ("size.pcd", _pcd_text(size="4.5 4 4"), ("malformed PCD",)),
    "pcd_count_one": ("count.pcd", _pcd_text(count="1 one 1"), ("malformed PCD", "'one'")),
    "pcd_count_2_for_x": ("countx.pcd", _pcd_text(count="2 1 1"), ("field 'x' has COUNT 2",)),
    "pcd_points_minus_1": ("neg1.pcd", _pcd_text(points="-1"), ("POINTS -1",)),
    "pcd_width_minus_3_no_points": ("negw.pcd", _pcd_text(width="-3", points=""),
                                    ("WIDTH x HEIGHT -3",)),
    "pcd_points_abc": ("abc.pcd", _pcd_text(points="abc"), ("valid POINTS",)),
    "pcd_empty_file": ("empty.pcd", b"", ("no DATA line",)),
    "ply_vertex_2.5": ("v25.ply", _ply_text(vertex="2.5"), ("'element vertex 2.5'",
                                                             "whole number")),
    "ply_vertex_minus_3": ("vneg.ply", _ply_text(vertex="-3"), ("'element vertex -3'",
                                                                "0 or more")),
    "ply_vertex_missing_count": ("vnone.ply", _ply_text(vertex=""), ("'element vertex'",
                                                                     "whole number")),
    "ply_bare_property_keyword": ("bare.ply", _ply_text(
        props="property float x\nproperty float y\nproperty float z\nproperty\n"),
        ("malformed PLY header line 'property'", "a type and a name")),
    "ply_property_z_without_name": ("noz.ply", _ply_text(
        props="property float x\nproperty float y\nproperty double\n"),
        ("'property double'", "a type and a name")),
    "ply_every_row_short": ("short.ply", _ply_text(body="1 2\n4 5\n"),
                            ("2 values", "3 properties")),
    "ply_one_row_short": ("short1.ply", _ply_text(body="1 2 3\n4 5\n"), ("differ in length",)),
    "ply_empty_file": ("empty.ply", b"", ("not a PLY file",)),
    "bin_17_bytes": ("b17.bin", b"\x01" * 17, ("17 bytes", "16 bytes")),
    "bin_15_bytes": ("b15.bin", b"\x01" * 15, ("15 bytes", "0 whole points")),
    "bin_1_byte": ("b1.bin", b"\x00", ("1 bytes",)),
    "bin_empty_file": ("empty.bin", b"", ("empty scan",)),
    "folder_named_scan.pcd": ("scan.pcd", None, ("a folder, not a scan file",)),
    "folder_named_scan.ply": ("scan.ply", None, ("a folder, not a scan file",)),
    "folder_named_scan.npy": ("scan.npy", None, ("a folder, not a scan file",)),
    "npy_complex64_points": ("cplx.npy", _npy(np.ones((5, 3), np.complex64)), ("complex64",)),
    "npy_complex128_with_imaginary": ("cplx2.npy", _npy(np.ones((5, 4)) * (1 + 2j)),
                                      ("complex128",)),
    "npy_object_points": ("obj.npy", _npy(np.ones((5, 3)).astype(object)),
                          ("not a readable .npy",)),
    "npy_bool_points": ("bool.npy", _npy(np.ones((5, 3), bool)), ("bool",)),
    "npy_empty_file": ("empty.npy", b"", ("not a readable .npy",)),
    "npy_zero_points": ("zero.npy", _npy(np.zeros((0, 3), np.float32)), ("empty scan",)),
}


@pytest.mark.parametrize("case", list(SCAN_FILES))
def test_malformed_scan_files_are_data_errors_naming_the_file(work: Path, case: str) -> None:
    from seqlpd.data.formats import read_points

    name, data, names = SCAN_FILES[case]
    f = work / name
    if data is None:
        f.mkdir()
    else:
        f.write_bytes(data)
    err = expect_error(work, DataError, (str(f), *names), lambda: read_points(f))
    assert str(err).count(name) == 1, str(err)


@pytest.mark.parametrize("case", ["pcd_count_one", "ply_every_row_short", "bin_17_bytes",
                                  "npy_complex64_points", "folder_named_scan.ply"])
def test_seqlpd_describe_of_a_malformed_scan_exits_2_and_writes_nothing(work: Path,
                                                                        case: str) -> None:
    name, data, names = SCAN_FILES[case]
    f = work / name
    good = work / "good.npy"
    np.save(good, _points())
    if data is None:
        f.mkdir()
    else:
        f.write_bytes(data)
    expect_cli_error(work, ["describe", str(good), str(f), "--descriptor", "m2dp", "--out",
                            str(work / "descriptors.npy")], (name, *names))


# ---- 8. checkpoints --------------------------------------------------------------------------
def _checkpoint(path: Path, change: Callable[[dict[str, Any]], object]) -> Path:
    torch = pytest.importorskip("torch")
    from seqlpd.nn.checkpoint import build_model, save_checkpoint

    small = {"output_dim": 16, "clusters": 4}
    good = save_checkpoint(path.with_name("tmp_good.pt"), build_model("lpd_light", **small),
                           "lpd_light", small)
    raw = torch.load(good, weights_only=True)
    good.unlink()
    change(raw)
    torch.save(raw, path)
    return path


def _poison(value: float) -> Callable[[dict[str, Any]], None]:
    def change(raw: dict[str, Any]) -> None:
        name = next(k for k, v in raw["state_dict"].items() if v.is_floating_point())
        raw["state_dict"][name].view(-1)[1] = value
    return change


def _edited(change: Callable[[dict[str, Any]], object]) -> Callable[[Path], object]:
    return lambda path: _checkpoint(path, change)


CHECKPOINTS: dict[str, tuple[Callable[[Path], object], tuple[str, ...]]] = {
    "architecture_resnet50": (_edited(lambda r: r.update(architecture="resnet50")),
                              ("architecture 'resnet50'", "valid: pointnetvlad")),
    "architecture_integer_42": (_edited(lambda r: r.update(architecture=42)),
                                ("architecture 42",)),
    "architecture_empty_string": (_edited(lambda r: r.update(architecture="")),
                                  ("architecture ''",)),
    "architecture_missing": (_edited(lambda r: r.pop("architecture")),
                             ("has no 'architecture' entry",)),
    "format_tag_missing": (_edited(lambda r: r.pop("format")), ("not a seqlpd checkpoint",)),
    "text_file": (lambda p: p.write_text("not a checkpoint\n"), ("cannot be read",)),
    "empty_file": (lambda p: p.write_bytes(b""), ("cannot be read",)),
    "npy_array_named_pt": (lambda p: p.write_bytes(_npy(np.zeros(3))), ("cannot be read",)),
    "zip_that_is_not_torch": (lambda p: _zip(p), ("cannot be read",)),
    "nan_weight": (_edited(_poison(float("nan"))), ("holds NaN or inf", "weight '")),
    "inf_weight": (_edited(_poison(float("inf"))), ("holds NaN or inf", "weight '")),
}


def _zip(path: Path) -> None:
    import zipfile

    with zipfile.ZipFile(path, "w") as z:
        z.writestr("hello.txt", "hello")


@pytest.mark.parametrize("through", ["load_checkpoint", "descriptor"])
@pytest.mark.parametrize("case", list(CHECKPOINTS))
def test_broken_checkpoints_are_data_errors_naming_the_file(work: Path, case: str,
                                                            through: str) -> None:
    pytest.importorskip("torch")
    from seqlpd.nn.checkpoint import load_checkpoint
    from seqlpd.plugins.registry import build

    make, names = CHECKPOINTS[case]
    ck = work / "model.pt"
    make(ck)
    if through == "load_checkpoint":
        expect_error(work, DataError, (str(ck), *names), lambda: load_checkpoint(ck))
    else:
        desc = build("descriptor", "lpd_light", weights=str(ck), output_dim=16, device="cpu")
        expect_error(work, DataError, (str(ck), *names),
                     lambda: desc.describe([_points(100)]))


# ---- 9. CLI outputs --------------------------------------------------------------------------
def _named(work: Path, name: str) -> Path:
    cfg = work / "named.yaml"
    cfg.write_text(yaml.safe_dump({"name": name, "descriptor": {"type": "m2dp"},
                                   "matcher": {"type": "single_frame"},
                                   "search": {"mode": "exhaustive"}}))
    return cfg


def _readonly(work: Path) -> Path:
    if os.geteuid() == 0:
        pytest.skip("running as root: a folder without write permission is still writable")
    ro = work / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    return ro


CLI_OUTPUTS: dict[str, tuple[Callable[[Path], list[str]], tuple[str, ...], bool]] = {
    # name: (arguments made in the folder, names in the message, a SeqlpdError (not usage))
    "run_out_below_a_file": (lambda w: ["run", "demo.yaml", "--out", str(
        _text(w / "notes.txt") / "sub")], ("notes.txt is a file, not a folder",), True),
    "run_online_out_is_a_file": (lambda w: ["run", "demo.yaml", "--online", "--out", str(
        _text(w / "notes.txt"))], ("notes.txt: a file, not a folder",), True),
    "run_out_in_a_read_only_folder": (lambda w: ["run", "demo.yaml", "--out", str(
        _readonly(w) / "results")], ("not writable",), True),
    "describe_out_below_a_file": (lambda w: ["describe", str(_scan(w)), "--descriptor", "m2dp",
                                             "--out", str(_text(w / "notes.txt") / "d.npy")],
                                  ("notes.txt is a file, not a folder",), True),
    "describe_out_is_the_current_folder": (lambda w: ["describe", str(_scan(w)),
                                                      "--descriptor", "m2dp", "--out", "."],
                                           ("a folder, not a file",), True),
    "describe_out_in_a_read_only_folder": (lambda w: [
        "describe", str(_scan(w)), "--descriptor", "m2dp", "--out",
        str(_readonly(w) / "d.npy")], ("not writable",), True),
    "config_name_dotdot": (lambda w: ["run", str(_named(w, "..")), "--out", "results"],
                           ("named.yaml", "name", "'..'"), True),
    "config_name_escaping_dotdot_slash": (lambda w: ["run", str(_named(w, "../escape")),
                                                     "--out", "results"],
                                          ("name", "'../escape'"), True),
    "config_name_with_slash": (lambda w: ["run", str(_named(w, "a/b")), "--out", "results"],
                               ("name", "'a/b'"), True),
    "config_name_empty": (lambda w: ["run", str(_named(w, "")), "--out", "results"],
                          ("name", "''"), True),
    "threshold_inf": (lambda w: ["run", "demo.yaml", "--online", "--threshold", "inf",
                                 "--out", "results"], ("online.threshold", "inf"), True),
    "threshold_minus_inf": (lambda w: ["run", "demo.yaml", "--online", "--threshold", "-inf",
                                       "--out", "results"], ("online.threshold", "-inf"), True),
    "threshold_not_a_number": (lambda w: ["run", "demo.yaml", "--online", "--threshold", "abc",
                                          "--out", "results"],
                               ("--threshold", "valid number"), False),
    "train_config_zero_bytes": (lambda w: ["train", str(_text(w / "train.yaml", ""))],
                                ("train.yaml", "training config is empty"), True),
    "train_config_only_document_marker": (
        lambda w: ["train", str(_text(w / "train.yaml", "---\n"))],
        ("train.yaml", "training config is empty"), True),
    "train_config_null": (lambda w: ["train", str(_text(w / "train.yaml", "null\n"))],
                          ("train.yaml", "training config is empty"), True),
    "train_config_empty_mapping": (lambda w: ["train", str(_text(w / "train.yaml", "{}\n"))],
                                   ("train.yaml", "training config is empty"), True),
    "train_config_whitespace": (lambda w: ["train", str(_text(w / "train.yaml", "\n  \n"))],
                                ("train.yaml", "training config is empty"), True),
}


def _text(path: Path, text: str = "keep me\n") -> Path:
    path.write_text(text)
    return path


def _scan(work: Path) -> Path:
    f = work / "scan.npy"
    np.save(f, _points())
    return f


@pytest.mark.parametrize("case", list(CLI_OUTPUTS))
def test_cli_outputs_that_cannot_be_written_exit_2_before_any_work(work: Path,
                                                                    case: str) -> None:
    make, names, seqlpd_error = CLI_OUTPUTS[case]
    args = make(work)
    try:
        expect_cli_error(work, args, names, seqlpd_error=seqlpd_error)
    finally:
        if (work / "ro").exists():
            (work / "ro").chmod(0o755)


# ---- 10. timestamps --------------------------------------------------------------------------
BAD_TIMESTAMPS: dict[str, tuple[Any, str]] = {
    "word_abc": ("abc", "str 'abc'"),
    "string_nan": ("nan", "str 'nan'"),
    "bytes_1.0": (b"1.0", "bytes b'1.0'"),
    "list_of_one": ([1.0], "shape (1,)"),
    "array_of_two": (np.array([1.0, 2.0]), "shape (2,)"),
    "array_1x1": (np.array([[1.0]]), "shape (1, 1)"),
    "float_nan": (float("nan"), "finite, got nan"),
    "float32_nan": (np.float32("nan"), "finite, got"),
    "plus_inf": (float("inf"), "finite, got inf"),
    "minus_inf": (float("-inf"), "finite, got -inf"),
    "bool_true": (True, "bool True"),
    "bool_false": (False, "bool False"),
    "numpy_bool": (np.True_, "True"),
    "complex": (1j, "complex"),
    "dict": ({"t": 1.0}, "number of seconds"),
    "backwards_by_a_tenth": (0.4, "goes backwards"),
    "backwards_to_negative": (-1.0, "timestamp -1.0 goes backwards"),
}


@pytest.mark.parametrize("entry", ["add", "add_descriptor"])
@pytest.mark.parametrize("case", list(BAD_TIMESTAMPS))
def test_bad_timestamps_are_input_errors_and_leave_the_map(
        work: Path, fed: LoopDetector, descriptors: np.ndarray, case: str, entry: str) -> None:
    value, names = BAD_TIMESTAMPS[case]
    state = detector_state(fed)
    call = (lambda: fed.add(_points(), timestamp=value)) if entry == "add" else \
        (lambda: fed.add_descriptor(descriptors[6], timestamp=value))
    expect_error(work, InputError, ("timestamp", names), call)
    assert detector_state(fed) == state
