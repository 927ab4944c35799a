"""Straight / curved segmentation (eq. 10) on the paper's paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.errors import ParameterError
from usv_salvage.paths import (
    DEFAULT_SEGMENTATION_R_MAX_RADPS,
    PAPER_WAYPOINTS,
    CubicPath,
    LinePath,
    Path,
    StraightArcPath,
    is_curved,
    is_curved_kernel,
    segment_path,
    segmentation_factor,
    segmentation_factor_kernel,
)

U_MPS = 5.0  # the paper's desired speed in both path runs


def labels(segs: list[tuple[float, float, str]]) -> list[str]:
    return [lab for _, _, lab in segs]


def assert_partition(path: Path, segs: list[tuple[float, float, str]]) -> None:
    assert segs[0][0] == 0.0 and segs[-1][1] == pytest.approx(path.length_m)
    for (_, e0, l0), (s1, _, l1) in zip(segs[:-1], segs[1:], strict=True):
        assert e0 == s1 and l0 != l1
    assert all(b > a for a, b, _ in segs)


def test_factor_and_threshold() -> None:
    # Radius 1000 m at 5 m/s asks for 0.005 rad/s: kappa = 1 against r_max = 0.005.
    assert segmentation_factor(1e-3, 5.0, 0.005) == pytest.approx(1.0)
    assert segmentation_factor(-1e-3, 5.0, 0.005) == pytest.approx(1.0)
    assert not is_curved(1e-3, 5.0, 0.005)
    assert is_curved(1.1e-3, 5.0, 0.005)
    arr = is_curved(np.array([0.0, 1e-3, -2e-3]), 5.0, 0.005)
    assert arr.tolist() == [False, False, True]
    # Threshold radius of the default at 5 m/s.
    r_c = U_MPS / (1.05 * DEFAULT_SEGMENTATION_R_MAX_RADPS)
    assert 1500.0 <= r_c <= 2000.0
    assert is_curved(1.0 / (r_c * 0.999), U_MPS) and not is_curved(1.0 / (r_c * 1.001), U_MPS)


def test_kernels_match_python_and_interpreted() -> None:
    for kap in (0.0, 5e-4, -7e-4, 2e-3, -1e-2):
        for u in (0.0, 1.0, 5.0):
            want = bool(is_curved(kap, u))
            assert is_curved_kernel(kap, u, DEFAULT_SEGMENTATION_R_MAX_RADPS, 1.05) == want
            assert is_curved_kernel.py_func(kap, u, DEFAULT_SEGMENTATION_R_MAX_RADPS, 1.05) == want
            assert segmentation_factor_kernel(kap, u, 0.003) == pytest.approx(
                segmentation_factor(kap, u, 0.003)
            )


def test_polynomial_paper_path_split() -> None:
    path = CubicPath(PAPER_WAYPOINTS)
    segs = segment_path(path, U_MPS)
    assert_partition(path, segs)
    assert labels(segs) == ["curved", "straight", "curved"]
    assert segs[0][1] == pytest.approx(601.7, abs=0.5)
    assert segs[1][1] == pytest.approx(900.7, abs=0.5)
    # The straight stretch contains the inflection point.
    s = path.sample(5001)
    sign_change = s.s_m[np.flatnonzero(np.diff(np.sign(s.curvature_1pm)))]
    assert len(sign_change) == 1 and segs[1][0] < sign_change[0] < segs[1][1]


def test_natural_spline_paper_path_split() -> None:
    path = CubicPath(PAPER_WAYPOINTS, method="spline")
    segs = segment_path(path, U_MPS)
    assert_partition(path, segs)
    assert labels(segs) == ["straight", "curved", "straight", "curved", "straight"]
    edges = [e for _, e, _ in segs[:-1]]
    assert edges == pytest.approx([87.6, 607.3, 777.4, 1343.8], abs=0.5)


def test_straight_arc_split_is_at_the_tangent_point() -> None:
    # Any arc below ~1587 m radius is curved at 5 m/s; the straight is straight.
    for radius in (100.0, 300.0, 1000.0):
        path = StraightArcPath((0.0, 300.0), 0.0, 400.0, radius, -math.pi / 2)
        segs = segment_path(path, U_MPS)
        assert labels(segs) == ["straight", "curved"]
        assert segs[0][1] == pytest.approx(path.arc_start_s_m, abs=1e-5)


def test_literal_turn_rate_leaves_paper_paths_straight() -> None:
    # With r_max of the order of a real turning rate nothing is curved (the tightest radius,
    # ~226 m, needs 0.022 rad/s at 5 m/s).
    for path in (CubicPath(PAPER_WAYPOINTS), CubicPath(PAPER_WAYPOINTS, method="spline")):
        assert labels(segment_path(path, U_MPS, r_max_radps=0.05)) == ["straight"]
        assert 1.0 / np.max(np.abs(path.sample(20001).curvature_1pm)) == pytest.approx(
            226.5 if path.table.shape[0] == 1 else 246.2, abs=0.1
        )


def test_boundaries_do_not_depend_on_sampling_step() -> None:
    path = CubicPath(PAPER_WAYPOINTS, method="spline")
    fine = segment_path(path, U_MPS, ds_m=0.5)
    coarse = segment_path(path, U_MPS, ds_m=5.0)
    assert labels(fine) == labels(coarse)
    assert [e for _, e, _ in fine] == pytest.approx([e for _, e, _ in coarse], abs=1e-5)


def test_zero_speed_is_all_straight_and_bad_parameters_raise() -> None:
    assert labels(segment_path(LinePath((0, 0), (10, 0)), 0.0)) == ["straight"]
    path = CubicPath(PAPER_WAYPOINTS)
    assert labels(segment_path(path, 0.0)) == ["straight"]
    with pytest.raises(ParameterError, match="r_max_radps"):
        segment_path(path, U_MPS, r_max_radps=0.0)
    with pytest.raises(ParameterError, match="speed_mps"):
        is_curved(0.1, -1.0)
    with pytest.raises(ParameterError, match="ds_m"):
        segment_path(path, U_MPS, ds_m=0.0)
    with pytest.raises(ParameterError, match="threshold"):
        segment_path(path, U_MPS, threshold=math.nan)
