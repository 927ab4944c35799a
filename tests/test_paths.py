"""Path layer: kernels against brute force, geometry, validation, spec round trips."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from usv_salvage.errors import PathError
from usv_salvage.paths import (
    N_COLS,
    PAPER_WAYPOINTS,
    CubicPath,
    DubinsPath,
    LinePath,
    Path,
    PolylinePath,
    Projection,
    StraightArcPath,
    path_eval,
    path_eval_many,
    path_from_spec,
    path_length,
    path_project,
)
from usv_salvage.paths import kernels as K

N_BRUTE = 20_000
SETTINGS = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --- strategies --------------------------------------------------------------------------------

coord = st.floats(-500.0, 500.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


def _distinct(pts: list[tuple[float, float]], min_step: float = 5.0) -> bool:
    return all(math.dist(a, b) >= min_step for a, b in zip(pts[:-1], pts[1:], strict=False))


@st.composite
def line_paths(draw: st.DrawFn) -> Path:
    a = (draw(coord), draw(coord))
    b = draw(st.tuples(coord, coord).filter(lambda p: math.dist(p, a) > 5.0))
    return LinePath(a, b)


@st.composite
def polyline_paths(draw: st.DrawFn) -> Path:
    pts = draw(st.lists(st.tuples(coord, coord), min_size=2, max_size=6).filter(_distinct))
    return PolylinePath(pts)


@st.composite
def increasing_x_points(draw: st.DrawFn, n: int) -> list[tuple[float, float]]:
    steps = draw(st.lists(st.floats(20.0, 400.0), min_size=n - 1, max_size=n - 1))
    x0 = draw(coord)
    xs = np.concatenate(([x0], x0 + np.cumsum(steps)))
    ys = draw(st.lists(st.floats(-200.0, 200.0), min_size=n, max_size=n))
    return [(float(x), float(y)) for x, y in zip(xs, ys, strict=True)]


@st.composite
def cubic_paths(draw: st.DrawFn) -> Path:
    kind = draw(st.sampled_from(["polynomial", "spline_x", "spline_chord"]))
    if kind == "polynomial":
        return CubicPath(draw(increasing_x_points(4)), method="polynomial")
    if kind == "spline_x":
        n = draw(st.integers(2, 6))
        bc = draw(st.sampled_from(["natural", "not-a-knot"]))
        return CubicPath(draw(increasing_x_points(n)), method="spline", bc_type=bc)
    # Chord-length splines through general points; consecutive turns bounded so the spline does
    # not form cusps, which is not what a planner would feed in.
    pts = draw(st.lists(st.tuples(coord, coord), min_size=3, max_size=6).filter(lambda p: _distinct(p, 30.0)))
    return CubicPath(pts, method="spline", parameterisation="chord")


@st.composite
def dubins_paths(draw: st.DrawFn) -> Path:
    start = (draw(coord), draw(coord), draw(angle))
    end = (draw(coord), draw(coord), draw(angle))
    radius = draw(st.floats(5.0, 150.0))
    if math.dist(start[:2], end[:2]) < 1.0:
        end = (end[0] + 10.0, end[1], end[2])
    return DubinsPath.shortest(start, end, radius)


@st.composite
def straight_arc_paths(draw: st.DrawFn) -> Path:
    return StraightArcPath(
        (draw(coord), draw(coord)),
        draw(angle),
        draw(st.floats(0.0, 500.0)),
        draw(st.floats(5.0, 300.0)),
        draw(st.floats(0.05, 2.0 * math.pi)) * draw(st.sampled_from([-1.0, 1.0])),
    )


any_path = st.one_of(line_paths(), polyline_paths(), cubic_paths(), dubins_paths(), straight_arc_paths())


@st.composite
def path_and_point(draw: st.DrawFn) -> tuple[Path, float, float]:
    path = draw(any_path)
    s = draw(st.floats(-0.1, 1.1)) * path.length_m
    x, y, g, _ = path_eval(path.table, s)
    off = draw(st.floats(-150.0, 150.0))
    jx, jy = draw(st.floats(-20.0, 20.0)), draw(st.floats(-20.0, 20.0))
    return path, x - off * math.sin(g) + jx, y + off * math.cos(g) + jy


def brute_min_dist(path: Path, lo: float, hi: float, x: float, y: float) -> tuple[float, float]:
    """(minimum sampled distance, sample spacing) over arc lengths [lo, hi]."""
    s = np.linspace(lo, hi, N_BRUTE + 1)
    xs, ys, _, _ = path_eval_many(path.table, s)
    return float(np.min(np.hypot(xs - x, ys - y))), (hi - lo) / N_BRUTE


def paper_paths() -> list[Path]:
    return [
        LinePath((0.0, 0.0), (100.0, 50.0)),
        PolylinePath([(0, 0), (100, 0), (100, 10), (0, 10)]),
        CubicPath(PAPER_WAYPOINTS),
        CubicPath(PAPER_WAYPOINTS, method="spline"),
        CubicPath([(0, 0), (100, 80), (0, 160), (-50, 40)], method="spline"),
        DubinsPath.shortest((0, 0, 0), (60, 20, 2.5), 25.0),
        StraightArcPath((0.0, 300.0), 0.0, 500.0, 300.0, math.pi / 2),
    ]


# --- projection ---------------------------------------------------------------------------------


@SETTINGS
@given(path_and_point())
def test_projection_matches_brute_force(case: tuple[Path, float, float]) -> None:
    path, x, y = case
    p = path.project(x, y)
    d_ours = math.hypot(p.x_m - x, p.y_m - y)
    d_brute, ds = brute_min_dist(path, 0.0, path.length_m, x, y)
    # Ours is the true minimum: no sample beats it, and the nearest sample is at most ds/2 away.
    assert d_ours <= d_brute + 1e-6
    assert d_brute <= d_ours + 0.5 * ds + 1e-6
    # The reported point is the path point at the reported arc length.
    px, py = path.point(p.s_m)
    assert math.hypot(px - p.x_m, py - p.y_m) < 1e-6
    assert 0.0 <= p.s_m <= path.length_m
    assert abs(p.cross_track_m) <= d_ours + 1e-9


def test_a_window_at_the_path_end_projects_onto_the_end():
    """A zero-width window at s = length (the last segment's s0 + length rounds below it) once
    skipped the last segment and returned its start (hypothesis found it: 112 of 300 of these)."""
    rng = np.random.default_rng(1)
    for _ in range(300):
        path = PolylinePath([(float(a), float(b)) for a, b in rng.uniform(-500.0, 500.0, (5, 2))])
        p = path.project(0.0, 279.0, s_hint_m=path.length_m, window_m=0.0)
        assert p.s_m == pytest.approx(path.length_m, abs=1e-6)


@SETTINGS
@given(path_and_point(), st.floats(0.0, 1.0), st.floats(0.0, 200.0))
def test_windowed_projection_matches_brute_force(
    case: tuple[Path, float, float], hint_frac: float, window: float
) -> None:
    path, x, y = case
    total = path.length_m
    hint = hint_frac * total
    p = path.project(x, y, s_hint_m=hint, window_m=window)
    lo, hi = max(hint - window, 0.0), min(hint + window, total)
    assert lo - 1e-6 <= p.s_m <= hi + 1e-6
    d_ours = math.hypot(p.x_m - x, p.y_m - y)
    d_brute, ds = brute_min_dist(path, lo, hi, x, y)
    assert d_ours <= d_brute + 1e-6
    assert d_brute <= d_ours + 0.5 * ds + 1e-6


def test_hint_keeps_local_branch_on_u_shaped_polyline() -> None:
    path = PolylinePath([(0, 0), (100, 0), (100, 10), (0, 10)])
    # (50, 6) is 4 m from the upper (return) branch and 6 m from the outgoing one.
    glob = path.project(50.0, 6.0)
    assert glob.y_m == pytest.approx(10.0) and glob.s_m == pytest.approx(160.0)
    local = path.project(50.0, 6.0, s_hint_m=48.0, window_m=30.0)
    assert local.s_m == pytest.approx(50.0)
    assert local.y_m == pytest.approx(0.0)
    assert local.cross_track_m == pytest.approx(6.0)  # left of the eastward branch
    assert glob.cross_track_m == pytest.approx(4.0)  # also left of the westward branch


def test_hint_keeps_local_branch_on_looping_dubins_and_arc() -> None:
    # A left arc of 1.9 pi after an eastward straight comes back close to the straight.
    path = StraightArcPath((0.0, 0.0), 0.0, 100.0, 20.0, 1.9 * math.pi)
    end_x, end_y, _ = path.end_pose
    x, y = end_x + 0.5, end_y - 1.0
    glob = path.project(x, y)
    assert glob.s_m < 100.0  # the straight is nearer
    local = path.project(x, y, s_hint_m=path.length_m - 3.0, window_m=20.0)
    assert local.s_m > 100.0
    assert local.curvature_1pm == pytest.approx(1.0 / 20.0)
    # LRL ending just behind its start: the middle loop passes near the end point, so the global
    # closest point of a position near the end lies mid-path, on the far branch.
    lrl = DubinsPath.from_word((0, 0, 0), (-8.0, 4.0, 0.0), 10.0, "LRL")
    ex, ey, _ = lrl.end_pose
    glob = lrl.project(ex, ey + 0.3)
    assert 20.0 < glob.s_m < lrl.length_m - 20.0
    p_end = lrl.project(ex, ey + 0.3, s_hint_m=lrl.length_m - 1.0, window_m=10.0)
    assert p_end.s_m > lrl.length_m - 11.0
    assert math.hypot(p_end.x_m - ex, p_end.y_m - ey) < 0.31


def test_cross_track_sign_on_eastward_line() -> None:
    path = LinePath((0.0, 0.0), (100.0, 0.0))
    left = path.project(30.0, 5.0)
    right = path.project(30.0, -5.0)
    assert left.cross_track_m == pytest.approx(5.0)
    assert right.cross_track_m == pytest.approx(-5.0)
    assert left.s_m == pytest.approx(30.0) and left.tangent_rad == 0.0


def test_projection_beyond_ends() -> None:
    for path in paper_paths():
        total = path.length_m
        x1, y1, g1 = path.end_pose
        far = path.project(x1 + 1000.0 * math.cos(g1), y1 + 1000.0 * math.sin(g1), total, 50.0)
        assert far.at_end and far.s_m == pytest.approx(total, abs=1e-9)
        assert far.tangent_rad == pytest.approx(g1, abs=1e-9)
        assert (far.x_m, far.y_m) == pytest.approx((x1, y1), abs=1e-6)
        x0, y0, g0 = path.start_pose
        before = path.project(x0 - 1000.0 * math.cos(g0), y0 - 1000.0 * math.sin(g0), 0.0, 50.0)
        assert before.s_m == pytest.approx(0.0, abs=1e-9) and not before.at_end


def test_projection_returns_frozen_dataclass() -> None:
    p = LinePath((0, 0), (10, 0)).project(1.0, 1.0)
    assert isinstance(p, Projection)
    with pytest.raises(AttributeError):
        p.s_m = 3.0  # type: ignore[misc]


def test_projection_rejects_bad_arguments() -> None:
    path = LinePath((0, 0), (10, 0))
    with pytest.raises(PathError, match="x_m"):
        path.project(math.nan, 0.0)
    with pytest.raises(PathError, match="s_hint_m"):
        path.project(0.0, 0.0, s_hint_m=-1.0)
    with pytest.raises(PathError, match="window_m"):
        path.project(0.0, 0.0, s_hint_m=1.0, window_m=-1.0)


# --- tangent, curvature, arc length ---------------------------------------------------------------


def test_line_tangent_and_curvature() -> None:
    path = PolylinePath([(0, 0), (30, 40), (30, 100)])
    assert path.length_m == pytest.approx(110.0)
    assert path.tangent_rad(10.0) == pytest.approx(math.atan2(40, 30))
    assert path.tangent_rad(60.0) == pytest.approx(math.pi / 2)
    assert np.all(path.curvature_1pm(np.linspace(0, 110, 50)) == 0.0)
    assert path.point(25.0) == pytest.approx((15.0, 20.0))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_arc_tangent_and_curvature(sign: float) -> None:
    r = 40.0
    path = StraightArcPath((10.0, -5.0), 0.3, 20.0, r, sign * 2.0)
    s = np.linspace(20.0 + 1e-9, path.length_m, 30)
    assert np.allclose(path.curvature_1pm(s), sign / r)
    assert path.curvature_1pm(10.0) == 0.0
    ends = path.end_pose
    assert ends[2] == pytest.approx(math.remainder(0.3 + sign * 2.0, 2 * math.pi))
    # Points stay on the circle; tangent advances linearly with s.
    x, y = path.point(s)
    cx = 10.0 + 20.0 * math.cos(0.3) - sign * r * math.sin(0.3)
    cy = -5.0 + 20.0 * math.sin(0.3) + sign * r * math.cos(0.3)
    assert np.allclose(np.hypot(x - cx, y - cy), r)
    g = path.tangent_rad(s)
    expect = np.array([math.remainder(0.3 + sign * (si - 20.0) / r, 2 * math.pi) for si in s])
    assert np.allclose(g, expect)


@pytest.mark.parametrize(
    "path",
    [
        CubicPath(PAPER_WAYPOINTS),
        CubicPath(PAPER_WAYPOINTS, method="spline"),
        CubicPath([(0, 0), (100, 80), (0, 160), (-50, 40)], method="spline"),
    ],
    ids=["polynomial", "natural_spline", "chord_spline"],
)
def test_cubic_tangent_and_curvature_match_finite_differences(path: Path) -> None:
    h = 1e-3
    s = np.linspace(1.0, path.length_m - 1.0, 400)
    xp, yp = path.point(s + h)
    xm, ym = path.point(s - h)
    x0, y0 = path.point(s)
    # Arc-length parameterisation: unit speed.
    assert np.allclose(np.hypot(xp - xm, yp - ym) / (2 * h), 1.0, atol=1e-6)
    fd_tangent = np.arctan2(yp - ym, xp - xm)
    assert np.allclose(np.angle(np.exp(1j * (fd_tangent - path.tangent_rad(s)))), 0.0, atol=1e-6)
    # Signed curvature = cross(r', r'') for a unit-speed curve.
    d1x, d1y = (xp - xm) / (2 * h), (yp - ym) / (2 * h)
    d2x, d2y = (xp - 2 * x0 + xm) / h**2, (yp - 2 * y0 + ym) / h**2
    assert np.allclose(d1x * d2y - d1y * d2x, path.curvature_1pm(s), atol=1e-5)


def test_cubic_arc_length_matches_quad() -> None:
    xs = np.array([p[0] for p in PAPER_WAYPOINTS])
    ys = np.array([p[1] for p in PAPER_WAYPOINTS])
    poly = np.polynomial.Polynomial.fit(xs, ys, 3)
    dpoly = poly.deriv()

    def arc(a: float, b: float) -> float:
        return quad(lambda x: math.sqrt(1.0 + dpoly(x) ** 2), a, b, epsabs=1e-12, epsrel=1e-13)[0]

    path = CubicPath(PAPER_WAYPOINTS)
    assert path.length_m == pytest.approx(arc(0.0, 1300.0), rel=1e-12)
    # Interior: s -> point inverts the arc-length function.
    for s in (1.0, 137.0, 600.0, 1234.5):
        x, y = path.point(s)
        assert y == pytest.approx(poly(x), abs=1e-8)
        assert arc(0.0, x) == pytest.approx(s, abs=1e-8)
    # Per interval of a parametric spline.
    sp = CubicPath([(0, 0), (100, 80), (0, 160), (-50, 40)], method="spline")
    for i in range(sp.table.shape[0]):
        row = sp.table[i]
        dx = np.polynomial.Polynomial(row[K.CUBIC_AX : K.CUBIC_AX + 4]).deriv()
        dy = np.polynomial.Polynomial(row[K.CUBIC_AY : K.CUBIC_AY + 4]).deriv()
        ref = quad(lambda t, dx=dx, dy=dy: math.hypot(dx(t), dy(t)), 0.0, 1.0, epsabs=1e-12, epsrel=1e-13)[0]
        assert row[K.LEN] == pytest.approx(ref, rel=1e-11)


def test_polynomial_passes_through_paper_waypoints_and_spline_differs() -> None:
    poly = CubicPath(PAPER_WAYPOINTS)
    nat = CubicPath(PAPER_WAYPOINTS, method="spline")
    nak = CubicPath(PAPER_WAYPOINTS, method="spline", bc_type="not-a-knot")
    for path in (poly, nat, nak):
        s = path.sample(20001)
        for wx, wy in PAPER_WAYPOINTS:
            assert np.min(np.hypot(s.x_m - wx, s.y_m - wy)) < 0.1
    # Not-a-knot through four points is the single cubic; natural is not.
    assert nak.length_m == pytest.approx(poly.length_m, rel=1e-12)
    assert abs(nat.length_m - poly.length_m) > 50.0
    assert poly.start_pose[:2] == pytest.approx((0.0, 200.0))
    assert poly.end_pose[:2] == pytest.approx((1300.0, 300.0))


def test_second_derivative_is_eq13() -> None:
    xs = np.array([p[0] for p in PAPER_WAYPOINTS])
    ys = np.array([p[1] for p in PAPER_WAYPOINTS])
    d2 = np.polynomial.Polynomial.fit(xs, ys, 3).deriv(2)
    path = CubicPath(PAPER_WAYPOINTS)
    s = np.linspace(0.0, path.length_m, 50)
    x, _ = path.point(s)
    assert np.allclose(path.second_derivative(s), d2(x), rtol=1e-8, atol=1e-12)
    assert np.all(np.sign(path.second_derivative(s)) == np.sign(path.curvature_1pm(s)))
    # Singular where the path heads north: inf-safe, never NaN; straight north gives 0.
    north = LinePath((0, 0), (0, 100))
    assert north.second_derivative(50.0) == 0.0
    arc = StraightArcPath((0.0, 0.0), 0.0, 0.0, 10.0, math.pi)
    vals = arc.second_derivative(np.linspace(0, arc.length_m, 101))
    assert not np.any(np.isnan(vals))
    assert float(K.second_derivative_kernel(math.pi / 2, 0.1)) > 1e10


def test_vectorised_queries_keep_shape() -> None:
    path = CubicPath(PAPER_WAYPOINTS, method="spline")
    s = np.linspace(0, path.length_m, 12).reshape(3, 4)
    x, y = path.point(s)
    assert x.shape == (3, 4) and y.shape == (3, 4)
    assert path.tangent_rad(s).shape == (3, 4)
    assert path.curvature_1pm(s).shape == (3, 4)
    assert path.second_derivative(s).shape == (3, 4)
    assert x[1, 2] == pytest.approx(path.point(float(s[1, 2]))[0])
    assert isinstance(path.point(3.0)[0], float)
    samples = path.sample(7)
    assert samples.s_m.shape == (7,) and samples.s_m[-1] == pytest.approx(path.length_m)
    with pytest.raises(PathError, match="'n'"):
        path.sample(1)


def test_point_clamps_s() -> None:
    path = LinePath((0, 0), (10, 0))
    assert path.point(-5.0) == (0.0, 0.0)
    assert path.point(50.0) == (10.0, 0.0)
    with pytest.raises(PathError, match="s_m"):
        path.point(math.nan)
    with pytest.raises(PathError, match="s_m"):
        path.curvature_1pm(np.array([0.0, math.inf]))


# --- the compiled table contract ----------------------------------------------------------------


@pytest.mark.parametrize("path", paper_paths(), ids=lambda p: type(p).__name__)
def test_table_layout(path: Path) -> None:
    t = path.table
    assert t.dtype == np.float64 and t.ndim == 2 and t.shape[1] == N_COLS
    assert t.flags.c_contiguous and not t.flags.writeable
    assert np.all(t[:, K.LEN] > 0.0)
    assert t[0, K.S0] == 0.0
    assert np.allclose(t[1:, K.S0], np.cumsum(t[:-1, K.LEN]))
    assert path_length(t) == pytest.approx(path.length_m)
    # Segments join up (C0) in position.
    for i in range(t.shape[0] - 1):
        s = t[i + 1, K.S0]
        a = K._segment_pose(t, i, t[i, K.LEN])
        b = K._segment_pose(t, i + 1, 0.0)
        assert math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-6, s
    with pytest.raises(ValueError):
        t[0, 0] = 1.0


@pytest.mark.parametrize("path", paper_paths(), ids=lambda p: type(p).__name__)
def test_interpreted_and_compiled_kernels_agree(path: Path) -> None:
    rng = np.random.default_rng(7)
    t = path.table
    total = path_length(t)
    assert path_length.py_func(t) == total
    for _ in range(20):
        s = rng.uniform(-10.0, total + 10.0)
        assert np.allclose(path_eval.py_func(t, s), path_eval(t, s), rtol=0, atol=1e-9)
        x, y = rng.uniform(-200, 1400), rng.uniform(-200, 600)
        for hint, window in ((-1.0, 0.0), (s, 40.0)):
            a = path_project.py_func(t, x, y, max(hint, -1.0), window)
            b = path_project(t, x, y, max(hint, -1.0), window)
            assert np.allclose(a, b, rtol=0, atol=1e-9)
    # A writable copy gives the same numbers as the read-only table.
    w = np.array(t)
    assert path_project(w, 10.0, 20.0, -1.0, 0.0) == path_project(t, 10.0, 20.0, -1.0, 0.0)


_NOJIT_SCRIPT = """
import json, math
from usv_salvage.paths import CubicPath, DubinsPath, PAPER_WAYPOINTS, path_project, path_eval
out = []
for p in (CubicPath(PAPER_WAYPOINTS), DubinsPath.shortest((0, 0, 0), (60, 20, 2.5), 25.0)):
    out.append([list(path_eval(p.table, 123.4)), list(path_project(p.table, 300.0, 50.0, -1.0, 0.0))])
print(json.dumps(out))
"""


def test_fully_interpreted_run_agrees() -> None:
    """NUMBA_DISABLE_JIT=1 runs the same source as plain Python; results must agree."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    res = subprocess.run(
        [sys.executable, "-c", _NOJIT_SCRIPT], env=env, capture_output=True, text=True, check=True
    )
    interp = json.loads(res.stdout)
    paths = (CubicPath(PAPER_WAYPOINTS), DubinsPath.shortest((0, 0, 0), (60, 20, 2.5), 25.0))
    for (ev, pr), p in zip(interp, paths, strict=True):
        assert np.allclose(ev, path_eval(p.table, 123.4), rtol=0, atol=1e-9)
        assert np.allclose(pr, path_project(p.table, 300.0, 50.0, -1.0, 0.0), rtol=0, atol=1e-9)


# --- validation and specs ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: PolylinePath([(0, 0)]), "at least 2"),
        (lambda: PolylinePath([(0, 0), (1, 1), (1, 1)]), "coincide"),
        (lambda: PolylinePath([(0, 0), (math.nan, 1)]), "finite"),
        (lambda: PolylinePath([(0, 0, 0), (1, 1, 1)]), "waypoints"),
        (lambda: LinePath((0, 0), (0, 0)), "end_xy"),
        (lambda: LinePath((0, 0), (math.inf, 0)), "end_xy"),
        (lambda: CubicPath([(0, 0), (1, 1), (2, 0)]), "spline"),
        (lambda: CubicPath([(0, 0), (2, 1), (1, 0), (3, 3)]), "increasing"),
        (lambda: CubicPath(PAPER_WAYPOINTS, method="linear"), "method"),  # type: ignore[arg-type]
        (lambda: CubicPath(PAPER_WAYPOINTS, method="spline", bc_type="x"), "bc_type"),  # type: ignore[arg-type]
        (lambda: StraightArcPath((0, 0), 0.0, 10.0, 0.0, 1.0), "arc_radius_m"),
        (lambda: StraightArcPath((0, 0), 0.0, 10.0, -5.0, 1.0), "-5.0"),
        (lambda: StraightArcPath((0, 0), 0.0, -1.0, 5.0, 1.0), "straight_length_m"),
        (lambda: StraightArcPath((0, 0), 0.0, 1.0, 5.0, 0.0), "arc_angle_rad"),
        (lambda: StraightArcPath((0, 0), 0.0, 1.0, 5.0, 7.0), "arc_angle_rad"),
        (lambda: StraightArcPath((0, 0), math.nan, 1.0, 5.0, 1.0), "heading_rad"),
    ],
)
def test_invalid_geometry_raises_path_error(build: Callable[[], object], match: str) -> None:
    with pytest.raises(PathError, match=match):
        build()


def test_path_error_is_value_error() -> None:
    with pytest.raises(ValueError):
        PolylinePath([(0, 0)])


@pytest.mark.parametrize("path", paper_paths(), ids=lambda p: type(p).__name__)
def test_spec_round_trip(path: Path) -> None:
    spec = path.to_spec()
    json.dumps(spec)  # plain data
    again = path_from_spec(spec)
    assert type(again) is type(path)
    assert np.allclose(again.table, path.table, rtol=0, atol=1e-12)


def test_spec_examples_from_brief() -> None:
    cubic = path_from_spec(
        {"type": "cubic", "waypoints": [list(p) for p in PAPER_WAYPOINTS], "method": "spline"}
    )
    assert cubic.table.shape[0] == 3
    dub = path_from_spec(
        {"type": "dubins", "start": [0, 0, 0], "end": [100, 50, 1.0], "turning_radius_m": 20}
    )
    assert isinstance(dub, DubinsPath)
    sa = path_from_spec(
        {
            "type": "straight_arc",
            "start_xy": [0, 300],
            "heading_rad": 0,
            "straight_length_m": 500,
            "arc_radius_m": 300,
            "arc_angle_rad": 1.5,
        }
    )
    assert sa.length_m == pytest.approx(500 + 450)
    poly = path_from_spec({"type": "polyline", "waypoints": [[0, 0], [1, 0]]})
    assert poly.length_m == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"waypoints": [[0, 0], [1, 1]]}, "'type'"),
        ({"type": "spiral"}, "'type'"),
        ({"type": "polyline"}, "'waypoints'"),
        ({"type": "polyline", "waypoints": [[0, 0]]}, "field 'waypoints'"),
        ({"type": "polyline", "waypoints": [[0, 0], [1, 1]], "speed": 3}, "'speed'"),
        ({"type": "cubic", "waypoints": [[0, 0], [1, 1]], "method": "poly"}, "'method'"),
        ({"type": "dubins", "start": [0, 0, 0], "end": [9, 9, 0]}, "'turning_radius_m'"),
        (
            {"type": "dubins", "start": [0, 0], "end": [9, 9, 0], "turning_radius_m": 1},
            "field 'start'",
        ),
        (
            {"type": "dubins", "start": [0, 0, 0], "end": [9, 9, 0], "turning_radius_m": -1},
            "field 'turning_radius_m'",
        ),
        (
            {
                "type": "dubins",
                "start": [0, 0, 0],
                "end": [9, 9, 0],
                "turning_radius_m": 1,
                "word": "SSS",
            },
            "'word'",
        ),
        (
            {
                "type": "straight_arc",
                "start_xy": [0, 0],
                "heading_rad": 0,
                "straight_length_m": 5,
                "arc_radius_m": "big",
                "arc_angle_rad": 1,
            },
            "field 'arc_radius_m'",
        ),
        ([1, 2, 3], "mapping"),
    ],
)
def test_spec_errors_name_the_field(spec: object, match: str) -> None:
    with pytest.raises(PathError, match=match):
        path_from_spec(spec)  # type: ignore[arg-type]
