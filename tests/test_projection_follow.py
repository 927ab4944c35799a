"""The followed projection (paths.kernels.path_follow): it starts from the path start and moves
continuously along the path -- closed loops, hairpins, figure-eights, the issue's 350 deg arc."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_salvage.guidance import make_guidance
from usv_salvage.guidance.closed_loop import run_closed_loop
from usv_salvage.guidance.metrics import cte_statistics
from usv_salvage.params import PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import CubicPath, PolylinePath, StraightArcPath
from usv_salvage.types import VesselState


def arc_350(radius_m: float = 300.0) -> StraightArcPath:
    return StraightArcPath((0.0, 0.0), 0.0, 0.0, radius_m, math.radians(350.0))


def figure_eight(size_m: float = 250.0) -> CubicPath:
    """A lemniscate through 17 waypoints (chord-parameterised spline); it crosses itself at the
    origin, once in each direction."""
    t = np.linspace(0.0, 2.0 * math.pi, 17)
    pts = np.column_stack([size_m * np.sin(t), size_m * np.sin(t) * np.cos(t)])
    return CubicPath(pts, method="spline")


def walk(path, points, window_m: float = 50.0):
    proj = None
    out = []
    for x, y in points:
        proj = path.follow(x, y, proj, window_m)
        out.append(proj)
    return out


def test_first_projection_near_the_start_of_a_closed_loop_is_the_start_not_the_end():
    path = arc_350()
    # 30 m behind the start: the path's end (10 deg short of the start) is closer.
    x, y = -30.0, 2.0
    ex, ey = path.point(path.length_m)
    assert math.hypot(x - ex, y - ey) < math.hypot(x, y)
    assert path.project(x, y).s_m > 0.9 * path.length_m  # the global search picks the end
    first = path.follow(x, y)
    assert first.s_m == 0.0 and not first.at_end
    # Beside the start, inside the circle, the first point is the one beside the vessel.
    beside = path.follow(20.0, 4.0)
    assert beside.s_m == pytest.approx(path.project(20.0, 4.0, 20.0).s_m) and beside.s_m < 25.0


def test_a_closed_loop_is_followed_all_the_way_round():
    path = StraightArcPath((0.0, 0.0), 0.0, 0.0, 100.0, 2.0 * math.pi)  # a full circle
    s = np.linspace(0.0, path.length_m, 400)
    x, y = path.point(s)
    n = np.column_stack([-np.sin(path.tangent_rad(s)), np.cos(path.tangent_rad(s))])
    pts = np.column_stack([x, y]) + 3.0 * np.sin(s / 40.0)[:, None] * n  # weaving around it
    got = np.array([p.s_m for p in walk(path, pts)])
    assert got[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(got) > 0.0) and got[-1] == pytest.approx(path.length_m)


def test_hairpin_the_projection_stays_on_its_leg():
    # Two 200 m legs 20 m apart; the vessel drifts 14 m off its leg towards the other near the turn.
    path = PolylinePath([(0.0, 0.0), (200.0, 0.0), (200.0, 20.0), (0.0, 20.0)])
    pts = [(x, 14.0 * max(0.0, (x - 150.0) / 35.0)) for x in np.linspace(100.0, 185.0, 60)]
    assert path.project(185.0, 14.0, 185.0).s_m > 220.0  # the windowed search jumps legs
    got = walk(path, pts)
    assert all(p.s_m < 200.0 for p in got)
    assert got[-1].s_m == pytest.approx(185.0) and got[-1].cross_track_m == pytest.approx(14.0)


def test_figure_eight_crossing_keeps_the_branch():
    path = figure_eight()
    s = np.linspace(0.0, path.length_m, 3000)
    x, y = path.point(s)
    pts = np.column_stack([x, y]) + np.column_stack([np.full_like(s, 2.0), np.full_like(s, -1.5)])
    got = np.array([p.s_m for p in walk(path, pts, window_m=400.0)])  # even with a huge window
    assert np.all(np.diff(got) > -1e-9)
    assert np.max(np.abs(got - s)) < 10.0


def test_windowed_result_is_kept_bit_for_bit_on_an_ordinary_run():
    path = CubicPath([[0.0, 200.0], [400.0, 100.0], [800.0, 400.0], [1300.0, 300.0]])
    s = np.linspace(0.0, path.length_m, 500)
    x, y = path.point(s)
    prev = None
    hint = None
    for xi, yi in zip(x + 7.0, y - 11.0, strict=True):
        a = path.follow(xi, yi, prev)
        b = path.project(xi, yi, hint)
        assert a == b
        prev, hint = a, a.s_m


@settings(max_examples=40, deadline=None)
@given(st.floats(-80.0, 80.0), st.floats(0.0, 1.0))
def test_first_follow_is_the_global_projection_beside_the_start(offset, frac):
    # A vessel beside the first stretch of an open path: the distance falls all the way to the
    # closest point, so the followed start is the global one.
    path = StraightArcPath((0.0, 0.0), 0.3, 300.0, 400.0, 1.2)
    s0 = 250.0 * frac
    x, y = path.point(s0)
    g = path.tangent_rad(s0)
    px, py = x - offset * math.sin(g), y + offset * math.cos(g)
    assert path.follow(px, py) == path.project(px, py)


def _followed_to_the_end(law_name: str, path, speed: float, duration: float, **kw):
    law = make_guidance(law_name, PAPER_SIM, TABLE1_GAINS, **kw)
    x, y, g = path.start_pose
    run = run_closed_loop(law, path, PAPER_SIM, TABLE1_GAINS, VesselState(x, y, g), duration, speed)
    return cte_statistics(run.cross_track_m, run.s_m, path.length_m, 0.1)


@pytest.mark.parametrize("law_name", ["los", "plos"])
def test_the_issues_350_degree_arc_is_followed_to_the_end(law_name):
    # The issue: the first projection picked the end, statistics covered one sample and the boat
    # sailed off along the end tangent. At 2 m/s (where LOS with 13 m is stable) every law
    # follows the whole arc.
    path = arc_350()
    stats = _followed_to_the_end(law_name, path, 2.0, path.length_m / 2.0 * 1.3, lookahead_m=13.0,
                                 **({"horizon_steps": 30} if law_name == "plos" else {}))
    assert stats["reached_end"] and stats["time_to_end_s"] > 0.9 * path.length_m / 2.0
    assert stats["cte_max_m"] < 10.0  # was 628 m: the boat sailed off along the end tangent


def test_a_figure_eight_is_followed_to_the_end():
    path = figure_eight()
    stats = _followed_to_the_end("los", path, 2.0, path.length_m / 2.0 * 1.3, lookahead_m=13.0)
    assert stats["reached_end"] and stats["time_to_end_s"] > 0.9 * path.length_m / 2.0
    assert stats["cte_max_m"] < 25.0  # LOS at 13 m on the tight ends of the loops


@pytest.mark.parametrize("make_path", [arc_350, figure_eight])
def test_plos_adaptive_follows_the_350_degree_arc_and_the_figure_eight_to_the_end(make_path):
    path = make_path()
    stats = _followed_to_the_end("plos-adaptive", path, 2.0, path.length_m / 2.0 * 1.3)
    assert stats["reached_end"] and stats["time_to_end_s"] > 0.9 * path.length_m / 2.0
    assert stats["cte_max_m"] < 10.0
