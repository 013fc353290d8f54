"""Conformance checks for descriptor extractors."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from seqlpd.core import DescriptorExtractor
from seqlpd.core.descriptor import KNOWN_INVARIANCES
from seqlpd.errors import InputError
from seqlpd.testing.results import CheckResult, Outcome, run_check
from seqlpd.testing.synthetic import rotate_yaw, street_cloud, translate

#: Relative change allowed for an invariance a component declares in ``invariances``.
INVARIANCE_TOL = 0.05
#: Largest difference, relative to the largest |value|, counted as float32 summation noise.
CLOSE_TOL = 1e-3
#: Point count of the "huge" cloud: a full 64-beam scan is about 120k points.
HUGE_POINTS = 150_000


def _close(a: np.ndarray, b: np.ndarray) -> tuple[bool, float]:
    """Equal up to float32 summation noise, relative to the descriptors' scale."""
    scale = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)), 1e-12)
    err = float(np.abs(a - b).max(initial=0.0)) / scale
    return err <= CLOSE_TOL, err


def _rel_change(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(float(np.linalg.norm(a)), 1e-12))


def descriptor_checks(ext: DescriptorExtractor,
                      factory: Callable[[], DescriptorExtractor]) -> list[CheckResult]:
    """Every descriptor check on ``ext``; ``factory`` builds a fresh, identical instance."""
    name = ext.name or type(ext).__name__
    if not ext.describes_points:
        return [precomputed_checks(ext, name)]
    cloud = street_cloud(4096, seed=0)
    others = [street_cloud(3000, seed=1), street_cloud(5000, seed=2)]
    declared = {str(s) for s in ext.invariances}
    cache: dict[str, np.ndarray] = {}

    def base() -> np.ndarray:
        """The descriptor of the reference cloud, computed once (learned models are slow)."""
        if "base" not in cache:
            cache["base"] = ext.describe([cloud])
        return cache["base"]

    def shape_dtype() -> Outcome:
        dim = ext.dim
        assert isinstance(dim, (int, np.integer)) and dim > 0, \
            f"dim must be a positive int, got {dim!r}"
        out = cache["batch"] = ext.describe([cloud, *others])
        assert out.shape == (3, dim), f"expected shape (3, {dim}) for 3 clouds, got {out.shape}"
        assert out.dtype == np.float32, f"expected float32, got {out.dtype}"
        assert np.isfinite(out).all(), "descriptor contains NaN or inf for a valid cloud"
        assert np.abs(out).max() > 0, "descriptor is all zeros for a 4096-point street scene"
        return "pass", f"(3, {dim}) float32, finite", None

    def determinism() -> Outcome:
        a, b = base(), ext.describe([cloud])
        ok, err = _close(a, b)
        assert ok, f"two calls on the same cloud differ (max relative difference {err:.3g})"
        c = factory().describe([cloud])
        ok, err = _close(a, c)
        assert ok, (f"a freshly built instance with the same parameters gives a different "
                    f"descriptor (max relative difference {err:.3g}); seed any randomness")
        return "pass", "repeat calls and a fresh instance agree", err

    def batch_vs_single() -> Outcome:
        batch = cache["batch"] if "batch" in cache else ext.describe([cloud, *others])
        single = np.concatenate([base(), *(ext.describe([c]) for c in others)])
        ok, err = _close(batch, single)
        assert ok, (f"a batch of 3 clouds of different sizes differs from describing them one "
                    f"by one (max relative difference {err:.3g})")
        return "pass", "batch of 3 equals per-cloud results", err

    def point_order() -> Outcome:
        perm = np.random.default_rng(7).permutation(len(cloud))
        a, b = base(), ext.describe([cloud[perm]])
        ok, err = _close(a, b)
        assert ok, f"shuffling the points changes the descriptor (max relative diff {err:.3g})"
        return "pass", "shuffled points give the same descriptor", err

    def invariance(label: str, transforms: list[np.ndarray]) -> Callable[[], Outcome]:
        def check() -> Outcome:
            ref, moved = base()[0], ext.describe(transforms)
            change = max(_rel_change(ref, m) for m in moved)
            text = f"relative change {change:.3g} under {label}"
            if label.split()[0] in declared:
                assert change <= INVARIANCE_TOL, (f"declared {label.split()[0]}-invariant but "
                                                  f"{text} (> {INVARIANCE_TOL})")
                return "pass", f"declared and measured: {text}", change
            return "info", f"measured (not declared): {text}", change
        return check

    def tiny() -> Outcome:
        base()  # an InputError only counts as a rejection if a normal cloud is accepted
        outcomes = []
        for n in (1, 2, 3, 10):
            try:
                out = ext.describe([cloud[:n]])
            except InputError:
                outcomes.append(f"{n}: InputError")
                continue
            assert out.shape == (1, ext.dim) and np.isfinite(out).all(), \
                f"a {n}-point cloud gave {out.shape} with non-finite values instead of InputError"
            outcomes.append(f"{n}: ok")
        try:
            ext.describe([cloud[:0]])
        except InputError:
            outcomes.append("0: InputError")
        else:
            raise AssertionError("an empty cloud was accepted; expected InputError")
        return "pass", "; ".join(outcomes), None

    def nan_cloud() -> Outcome:
        base()
        bad = cloud.copy()
        bad[::20, :3] = np.nan
        try:
            out = ext.describe([bad])
        except InputError as exc:
            return "pass", f"rejected with InputError: {str(exc)[:80]}", None
        raise AssertionError(f"a cloud with {len(bad[::20])} NaN points was accepted (output "
                             f"finite: {bool(np.isfinite(out).all())}); expected InputError")

    def huge() -> Outcome:
        big = street_cloud(HUGE_POINTS, seed=3)
        t0 = time.perf_counter()
        out = ext.describe([big])
        ms = (time.perf_counter() - t0) * 1e3
        assert out.shape == (1, ext.dim) and np.isfinite(out).all(), \
            f"a {HUGE_POINTS}-point cloud gave shape {out.shape} or non-finite values"
        return "pass", f"{HUGE_POINTS} points in {ms:.0f} ms", ms

    def capabilities() -> Outcome:
        unknown = sorted(declared - set(KNOWN_INVARIANCES))
        assert not unknown, (f"unknown invariances {unknown} declared; known: "
                             f"{', '.join(KNOWN_INVARIANCES)}")
        ident = ext.checkpoint_identity()
        assert ident is None or isinstance(ident, dict), \
            f"checkpoint_identity must return None or a dict, got {type(ident).__name__}"
        turned = ext.describe([rotate_yaw(cloud, 60.0)])[0]
        yaw = ext.relative_yaw(turned, base()[0])
        if yaw is None:
            return "pass", "invariances known; relative_yaw not offered", None
        assert isinstance(yaw, float) and np.isfinite(yaw), \
            f"relative_yaw must return a finite float or None, got {yaw!r}"
        err = abs((np.degrees(yaw) + 60.0 + 180.0) % 360.0 - 180.0)
        assert err <= 15.0, (f"the query is the reference turned by +60 deg, so the yaw that "
                             f"maps it back is -60 deg; relative_yaw gave "
                             f"{np.degrees(yaw):.1f} deg")
        return "pass", f"relative_yaw within {err:.1f} deg of the truth", err

    yaws = [rotate_yaw(cloud, d) for d in (30.0, 90.0, 180.0)]
    shifts = [translate(cloud, (0.5, 0.0, 0.0)), translate(cloud, (0.0, -0.5, 0.0))]
    checks: list[tuple[str, Callable[[], Outcome]]] = [
        ("shape_dtype", shape_dtype),
        ("determinism", determinism),
        ("batch_vs_single", batch_vs_single),
        ("point_order", point_order),
        ("yaw_invariance", invariance("yaw rotation by 30/90/180 deg", yaws)),
        ("translation_invariance", invariance("translation by 0.5 m", shifts)),
        ("tiny_clouds", tiny),
        ("nan_points", nan_cloud),
        ("huge_cloud", huge),
        ("capabilities", capabilities),
    ]
    return [run_check(name, check, fn) for check, fn in checks]



def precomputed_checks(ext: DescriptorExtractor, name: str) -> CheckResult:
    """An extractor that describes no clouds must say so with an InputError."""

    def refuses_clouds() -> Outcome:
        try:
            ext.describe([street_cloud(512, seed=0)])
        except InputError as exc:
            return "pass", f"describes no point clouds: {str(exc)[:70]}", None
        raise AssertionError("describes_points is False, but describe() accepted a cloud")

    return run_check(name, "refuses_clouds", refuses_clouds)
