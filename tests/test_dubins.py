"""Dubins paths: exact end poses for all six words, optimality, symmetries, textbook cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from usv_salvage.errors import PathError
from usv_salvage.paths import DUBINS_WORDS, KIND_ARC, KIND_LINE, DubinsPath, StraightArcPath
from usv_salvage.paths import kernels as K

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

coord = st.floats(-300.0, 300.0, allow_nan=False)
heading = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
poses = st.tuples(coord, coord, heading)
radii = st.floats(1.0, 200.0)


def heading_error(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def assert_pose(actual: tuple[float, float, float], wanted: tuple[float, float, float]) -> None:
    assert math.hypot(actual[0] - wanted[0], actual[1] - wanted[1]) < 1e-6
    assert heading_error(actual[2], wanted[2]) < 1e-9


def mirror(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """Reflection in the x axis: left turns become right turns."""
    return p[0], -p[1], -p[2]


def reverse(p: tuple[float, float, float]) -> tuple[float, float, float]:
    return p[0], p[1], p[2] + math.pi


@SETTINGS
@given(poses, poses, radii)
def test_every_feasible_word_starts_and_ends_at_the_requested_poses(start, end, r) -> None:
    assume(math.dist(start[:2], end[:2]) > 1e-3)
    lengths = DubinsPath.all_words(start, end, r)
    assert "LSL" in lengths and "RSR" in lengths  # CSC with equal turns always exists
    for word, length in lengths.items():
        path = DubinsPath.from_word(start, end, r, word)
        assert path.word == word
        assert path.length_m == pytest.approx(length, rel=1e-12, abs=1e-9)
        assert sum(path.segment_lengths_m) == pytest.approx(length, rel=1e-12, abs=1e-9)
        assert_pose(path.start_pose, start)
        assert_pose(path.end_pose, end)
        # Rows are arcs of the requested radius (signed as the word says) and lines.
        t = path.table
        letters = [c for c, s in zip(word, path.segment_lengths_m, strict=True) if s > 1e-10 * r]
        assert len(letters) == t.shape[0]
        for row, letter in zip(t, letters, strict=True):
            if letter == "S":
                assert row[K.KIND] == KIND_LINE
            else:
                assert row[K.KIND] == KIND_ARC and row[K.ARC_RADIUS] == r
                assert row[K.ARC_DIR] == (1.0 if letter == "L" else -1.0)
        # Tangent is continuous along the path (G1).
        s = np.linspace(0.0, path.length_m, 2001)
        g = path.tangent_rad(s)
        jumps = np.abs(np.angle(np.exp(1j * np.diff(g))))
        assert np.max(jumps) <= (s[1] - s[0]) / r + 1e-9


@SETTINGS
@given(poses, poses, radii)
def test_shortest_is_no_longer_than_any_feasible_word(start, end, r) -> None:
    assume(math.dist(start[:2], end[:2]) > 1e-3)
    lengths = DubinsPath.all_words(start, end, r)
    best = DubinsPath.shortest(start, end, r)
    assert all(best.length_m <= v + 1e-9 for v in lengths.values())
    assert best.length_m >= math.dist(start[:2], end[:2]) - 1e-9
    assert_pose(best.end_pose, end)
    # Shkel & Lumelsky: a CCC word can only be optimal when the poses are closer than 4 r.
    if (
        best.word in ("RLR", "LRL")
        and best.length_m < min(lengths.get(w, math.inf) for w in ("LSL", "RSR", "LSR", "RSL")) - 1e-9
    ):
        assert math.dist(start[:2], end[:2]) < 4.0 * r + 1e-9


@SETTINGS
@given(poses, poses, radii)
def test_shortest_length_is_mirror_and_reversal_symmetric(start, end, r) -> None:
    assume(math.dist(start[:2], end[:2]) > 1e-3)
    length = DubinsPath.shortest(start, end, r).length_m
    mirrored = DubinsPath.shortest(mirror(start), mirror(end), r)
    assert mirrored.length_m == pytest.approx(length, rel=1e-9, abs=1e-9)
    # Driving the path backwards is a Dubins path between the reversed poses.
    backwards = DubinsPath.shortest(reverse(end), reverse(start), r)
    assert backwards.length_m == pytest.approx(length, rel=1e-9, abs=1e-9)


def test_word_mirror_swaps_left_and_right() -> None:
    start, end, r = (0.0, 0.0, 0.3), (40.0, 25.0, -1.2), 10.0
    a = DubinsPath.all_words(start, end, r)
    b = DubinsPath.all_words(mirror(start), mirror(end), r)
    swap = str.maketrans("LR", "RL")
    assert {w.translate(swap): v for w, v in a.items()} == pytest.approx(b)


def test_textbook_cases() -> None:
    # Straight ahead: pure straight line (LSL and RSR tie, with zero-length turns skipped).
    p = DubinsPath.shortest((0, 0, 0), (10, 0, 0), 1.0)
    assert p.length_m == pytest.approx(10.0)
    assert p.table.shape[0] == 1 and p.table[0, K.KIND] == KIND_LINE
    # U-turn onto the parallel lane 2 r away: one half circle, length pi r.
    p = DubinsPath.shortest((0, 0, 0), (0, 6, math.pi), 3.0)
    assert p.length_m == pytest.approx(3 * math.pi)
    assert p.word == "LSL" and p.table.shape[0] == 1
    # Straight then a left quarter turn: 9 + pi/2.
    p = DubinsPath.shortest((0, 0, 0), (10, 1, math.pi / 2), 1.0)
    assert p.length_m == pytest.approx(9.0 + math.pi / 2)
    assert p.word == "LSL"
    # Right quarter circle.
    p = DubinsPath.shortest((0, 0, math.pi / 2), (2, 2, 0.0), 2.0)
    assert p.length_m == pytest.approx(math.pi)
    # (LSR with empty L and S ties with RSR/RSL: check the geometry, not the name.)
    assert p.table.shape[0] == 1 and p.table[0, K.ARC_DIR] == -1.0
    assert p.curvature_1pm(1.0) == pytest.approx(-0.5)
    # Turning round on the spot: CCC through the equilateral triangle of circle centres,
    # arcs pi/3 + 5 pi/3 + pi/3 = 7 pi r / 3, shorter than any CSC (2 pi + 2 and more).
    p = DubinsPath.shortest((0, 0, 0), (0, 0, math.pi), 2.0)
    assert p.word in ("RLR", "LRL")
    assert p.length_m == pytest.approx(7 * math.pi * 2.0 / 3)
    assert p.segment_lengths_m == pytest.approx((2 * math.pi / 3, 10 * math.pi / 3, 2 * math.pi / 3))


def test_word_order_and_names() -> None:
    assert DUBINS_WORDS == ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (((0, 0, 0), (10, 0, 0), 0.0), "turning_radius_m"),
        (((0, 0, 0), (10, 0, 0), -2.0), "-2.0"),
        (((0, 0, 0), (10, 0, 0), math.nan), "turning_radius_m"),
        (((0, 0, 0), (10, 0, 0), math.inf), "turning_radius_m"),
        (((0, 0, 0), (0, 0, 0), 5.0), "end_pose"),
        (((1, 2, 0.5), (1, 2, 0.5 + 2 * math.pi), 5.0), "end_pose"),
        (((0, 0, math.nan), (10, 0, 0), 5.0), "start_pose"),
        (((0, 0), (10, 0, 0), 5.0), "start_pose"),
        (((0, 0, 0), (10, 0, 0, 1), 5.0), "end_pose"),
    ],
)
def test_degenerate_inputs_raise(args, match: str) -> None:
    with pytest.raises(PathError, match=match):
        DubinsPath.shortest(*args)
    with pytest.raises(PathError, match=match):
        DubinsPath.all_words(*args)


def test_bad_or_infeasible_word_raises() -> None:
    with pytest.raises(PathError, match="'word'"):
        DubinsPath.from_word((0, 0, 0), (100, 0, 0), 5.0, "SLS")
    # Far apart: the middle circle of CCC cannot touch both end circles.
    assert "RLR" not in DubinsPath.all_words((0, 0, 0), (100, 0, 0), 5.0)
    with pytest.raises(PathError, match="'RLR' is infeasible"):
        DubinsPath.from_word((0, 0, 0), (100, 0, 0), 5.0, "RLR")


def test_same_position_different_heading_is_a_valid_path() -> None:
    p = DubinsPath.shortest((5, 5, 0), (5, 5, math.pi / 2), 4.0)
    assert_pose(p.end_pose, (5, 5, math.pi / 2))
    assert p.length_m > 0.0


def test_straight_arc_path_geometry() -> None:
    # An example of the paper's Fig. 15 shape: 500 m east, then a left quarter circle of 300 m.
    path = StraightArcPath((0.0, 300.0), 0.0, 500.0, 300.0, math.pi / 2)
    assert path.length_m == pytest.approx(500.0 + 150.0 * math.pi)
    assert path.end_pose == pytest.approx((800.0, 600.0, math.pi / 2))
    assert path.arc_start_s_m == 500.0
    assert path.curvature_1pm(499.0) == 0.0
    assert path.curvature_1pm(501.0) == pytest.approx(1 / 300.0)
    right = StraightArcPath((0.0, 0.0), 0.0, 0.0, 50.0, -math.pi)
    assert right.table.shape[0] == 1
    assert right.end_pose == pytest.approx((0.0, -100.0, math.pi))
