"""The conformance kit over every registered component (built-in and third-party), and the
kit's own ability to catch broken components."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from seqlpd.core import Clusterer, Matcher
from seqlpd.testing import (
    check_clusterer,
    check_descriptor,
    check_matcher,
    check_registered,
    format_results,
    registered_components,
)
from seqlpd.types import Candidate
from tests._plugin_fakes import Histogram, TinyParams, WrongShape


def _cases() -> list:
    """Every registered component; learned ones (a ``weights`` parameter) run with -m slow."""
    from seqlpd.plugins.registry import get_registry

    reg = get_registry()
    out = []
    for kind, name in registered_components():
        learned = "weights" in reg.get(kind, name).cls.Params.model_fields
        out.append(pytest.param(kind, name, id=f"{kind}-{name}",
                                marks=[pytest.mark.slow] if learned else []))
    return out


@pytest.mark.parametrize(("kind", "name"), _cases())
def test_registered_component_conforms(kind: str, name: str) -> None:
    results = check_registered(kind, name)
    bad = [r for r in results if not r.passed]
    assert not bad, format_results(bad)
    if all(r.status == "skip" for r in results):
        pytest.skip(f"{kind} '{name}': {results[0].message}")


def statuses(results: list) -> dict[str, str]:
    return {r.check: r.status for r in results}


def test_good_fake_descriptor_passes_and_invariances_are_measured() -> None:
    results = check_descriptor(Histogram)
    st = statuses(results)
    assert all(v != "fail" for v in st.values()), format_results(results)
    # a range histogram is exactly yaw invariant: measured, reported as info, value ~0
    yaw = next(r for r in results if r.check == "yaw_invariance")
    assert yaw.status == "info" and yaw.value is not None and yaw.value < 1e-3


def test_wrong_shape_fails_saying_what_was_expected() -> None:
    results = check_descriptor(WrongShape)
    shape = next(r for r in results if r.check == "shape_dtype")
    assert shape.status == "fail"
    assert "returned shape (3, 9), expected (3, 8)" in shape.message
    # its InputError on every input must not pass for a deliberate rejection of bad clouds
    assert all(r.status == "fail" for r in results), format_results(results)


def test_declared_invariance_is_checked() -> None:
    class ClaimsYaw(Histogram):
        """Claims yaw invariance it does not have (adds the mean x)."""

        name: ClassVar[str] = "claims_yaw"
        invariances: ClassVar[tuple[str, ...]] = ("yaw",)

        def _describe(self, clouds: list[np.ndarray]) -> np.ndarray:
            out = super()._describe(clouds)
            out[:, 0] += np.array([c[:, 0].mean() for c in clouds])
            return out

    yaw = next(r for r in check_descriptor(ClaimsYaw) if r.check == "yaw_invariance")
    assert yaw.status == "fail" and "declared yaw-invariant" in yaw.message


def test_nan_accepting_and_order_dependent_descriptors_fail() -> None:
    class Sloppy(Histogram):
        """Ignores the input checks and uses the first point."""

        name: ClassVar[str] = "sloppy"

        def describe(self, clouds):  # type: ignore[no-untyped-def,override]
            return np.stack([np.nan_to_num(c[0, :3]) for c in clouds]).astype(np.float32)

        @property
        def dim(self) -> int:
            return 3

    st = statuses(check_descriptor(Sloppy))
    assert st["nan_points"] == "fail" and st["point_order"] == "fail"
    assert st["tiny_clouds"] == "fail"  # crashes on the empty cloud with IndexError


def test_clusterer_with_bad_super_keyframes_fails() -> None:
    class Bad(Clusterer[TinyParams]):
        """Labels by sign of the first coordinate, and lies about its super keyframes."""

        name: ClassVar[str] = "bad_clusterer"

        def _fit(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            labels = (x[:, 0] > 0).astype(np.int64)
            return labels, np.stack([x[labels == k].mean(0) for k in (0, 1)])

        def fit(self, descriptors: np.ndarray):  # type: ignore[no-untyped-def]
            res = super().fit(descriptors)
            return type(res)(res.labels, res.centres, res.super_keyframes[::-1], res.info)

    st = statuses(check_clusterer(Bad))
    assert st["fit"] == "pass" and st["super_keyframes_are_members"] == "fail"


def test_matcher_that_returns_recent_unsorted_frames_fails() -> None:
    class CarelessParams(TinyParams):
        exclude_recent: int = 50

    class Careless(Matcher[CarelessParams]):
        """Ignores the limit and returns candidates in reverse order of quality."""

        name: ClassVar[str] = "careless"

        def _fit(self, database: np.ndarray) -> None:
            self.db = database

        def _match(self, query: np.ndarray, *, limit: int, candidates: np.ndarray | None,
                   k: int) -> tuple[tuple[Candidate, ...], float]:
            d = np.linalg.norm(self.db - query[-1], axis=1)
            idx = np.argsort(d)[:k][::-1]
            return tuple(Candidate(int(i), float(d[i])) for i in idx), 1.0

    st = statuses(check_matcher(Careless))
    assert st["sorted_candidates"] == "fail"
    assert st["recent_frames_excluded"] == "fail"
    assert st["empty_database"] == "pass"


def test_kitti_dataset_conforms_on_real_scans() -> None:
    from pathlib import Path

    from seqlpd.plugins.registry import get_registry

    seq = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti_scans" \
        / "sequences" / "00"
    if not seq.exists():
        pytest.skip(f"real KITTI scans not found: {seq}")
    if "kitti" not in get_registry().names("dataset"):
        pytest.skip("no 'kitti' dataset registered")
    results = check_registered("dataset", "kitti", path=str(seq), published_tr=True,
                               partial=True)
    assert [r.status for r in results] == ["pass"] * 3, format_results(results)
