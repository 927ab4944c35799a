"""plos-adaptive: convergence where LOS with the paper's lookahead does not, a design read off the
boat, the water estimate, and the law name accepted wherever law names are."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.guidance import LAW_NAMES, check_law_name, make_guidance
from usv_salvage.guidance import adaptive_kernels as AK
from usv_salvage.guidance.closed_loop import run_closed_loop
from usv_salvage.guidance.design import adaptive_design
from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import LinePath
from usv_salvage.types import VesselState


def adaptive(vessel=PAPER_SIM, **kw):
    return make_guidance("plos-adaptive", vessel, TABLE1_GAINS, **kw)


@pytest.mark.parametrize("speed", [2.0, 3.0, 5.0])
def test_converges_from_30_m_off_a_straight_line_where_los_13_m_does_not(speed):
    line = LinePath((0.0, 0.0), (speed * 400.0 + 500.0, 0.0))
    start = VesselState(0.0, 30.0, 0.0)
    ours = run_closed_loop(adaptive(), line, PAPER_SIM, TABLE1_GAINS, start, 360.0, speed)
    los = run_closed_loop(make_guidance("los", PAPER_SIM, TABLE1_GAINS, lookahead_m=13.0), line,
                          PAPER_SIM, TABLE1_GAINS, start, 360.0, speed)
    last = ours.time_s >= 260.0
    assert np.abs(ours.cross_track_m[last]).max() < 0.5
    assert np.abs(los.cross_track_m[last]).max() > 5.0  # LOS limit-cycles (tens of metres)


def test_lookahead_grows_with_the_way_the_boat_gathers():
    """From rest the lookahead is the one for the speed the boat has (short), and it reaches the
    design value at the desired speed once the boat has gathered way; it never shrinks again."""
    line = LinePath((0.0, 0.0), (3000.0, 0.0))
    law = adaptive()
    law.set_context(2.0)
    first = law.update(line, VesselState(0.0, 30.0, 0.0), 0.1)
    design = law.design.at(2.0)["lookahead_m"]
    assert first.diagnostics["lookahead_m"] < 0.2 * design
    run = run_closed_loop(adaptive(), line, PAPER_SIM, TABLE1_GAINS, VesselState(0.0, 30.0, 0.0),
                          200.0, 2.0)
    assert run.ok and np.abs(run.cross_track_m[run.time_s >= 150.0]).max() < 0.5


def test_the_horizon_sees_the_approach_through():
    """Far off the path the horizon grows by the time to cover the offset at the desired speed
    (the terminal cost is the LOS core's, valid near the path); on the path it is the core's."""
    line = LinePath((0.0, 0.0), (3000.0, 0.0))
    steps = {}
    for off in (0.0, 30.0):
        law = adaptive()
        law.set_context(2.0)
        steps[off] = law.update(line, VesselState(0.0, off, 0.0), 0.1).diagnostics["horizon_steps"]
    assert steps[30.0] - steps[0.0] == pytest.approx(30.0 / 2.0 / 0.1, abs=1.0)


def test_a_steep_start_in_a_strong_current_does_not_spin_the_boat():
    """The held-out case in which the printed model spins at rest in a 0.49 m/s current (30 m
    off): the paper's PLOS turns through 33 rad in the first minute at up to 6.7 rad/s, and so
    did plos-adaptive (7 rad/s) before its first call picked the drift offset from a grid over
    the bound; now the prediction avoids most of it."""
    from usv_salvage.guidance.closed_loop import L_PSI, L_R
    from usv_salvage.guidance.heldout import heldout_cases

    case = next(c for c in heldout_cases() if c.name == "arc-3 2mps off30 current")

    def turning(name):
        run = run_closed_loop(make_guidance(name, PAPER_SIM, TABLE1_GAINS), case.path, PAPER_SIM,
                              TABLE1_GAINS, case.initial, 60.0, case.speed_mps,
                              current_xy_mps=case.current_xy_mps)
        psi = run.log[:, L_PSI]
        return np.abs(np.diff(psi)).sum(), np.abs(run.log[:, L_R]).max(), np.abs(psi - psi[0]).max()

    ours, paper = turning("plos-adaptive"), turning("plos")
    assert paper[0] > 20.0 and paper[1] > 5.0  # the case does spin the paper's law
    assert ours[0] < 0.5 * paper[0] and ours[1] < 0.5 * paper[1]
    assert ours[2] < math.pi  # never a full turn away from the start


def test_design_is_read_off_each_boat():
    big = adaptive_design(PAPER_SIM, TABLE1_GAINS, adaptive().params)
    small = adaptive_design(PAPER_EXPERIMENT, TABLE1_GAINS, adaptive(PAPER_EXPERIMENT).params)
    for d in (big, small):
        assert np.all(np.diff(d.speeds_mps) > 0.0)
        assert np.all(np.diff(d.lookahead_m) > 0.0)       # a faster boat looks further ahead
        assert np.all(np.diff(d.sideslip_max_rad) < 0.0)  # and can drift less in its tightest turn
        assert np.all(d.time_constant_s > 0.0) and np.all(np.isfinite(d.terminal_cc))
    # Each boat's own numbers, not a constant: the top speeds, lookaheads at 1.5 m/s and drift
    # bounds differ.
    assert big.speeds_mps[-1] > 3.0 * small.speeds_mps[-1]
    assert big.at(1.5)["lookahead_m"] != pytest.approx(small.at(1.5)["lookahead_m"], rel=0.2)
    assert big.at(5.0)["sideslip_max_rad"] != pytest.approx(math.radians(15.0), rel=0.2)


def test_water_estimate_finds_a_cross_current_and_removes_the_offset():
    line = LinePath((0.0, 0.0), (3000.0, 0.0))
    current = (0.1, 0.3)
    law = adaptive()
    run = run_closed_loop(law, line, PAPER_SIM, TABLE1_GAINS, VesselState(0.0, 0.0, 0.0), 500.0, 3.0,
                          current_xy_mps=current)
    assert law.gstate[AK.GS_PA_CUR_X] == pytest.approx(current[0], abs=0.01)
    assert law.gstate[AK.GS_PA_CUR_Y] == pytest.approx(current[1], abs=0.01)
    assert np.abs(run.cross_track_m[run.time_s >= 400.0]).max() < 0.2


def test_state_is_finite_and_reset_from_rest():
    law = adaptive()
    law.set_context(5.0)
    out = law.update(LinePath((0.0, 0.0), (100.0, 0.0)), VesselState(0.0, 40.0, 0.0), 0.1)
    assert math.isfinite(out.psi_d_rad)
    assert abs(out.diagnostics["beta_rad"]) <= out.diagnostics["beta_max_rad"]
    assert {"horizon_steps", "water_x_mps", "predicted_cost"} <= set(out.diagnostics)


def test_the_name_is_accepted_wherever_law_names_are(tmp_path):
    from usv_salvage.cli import build_parser
    from usv_salvage.experiments.paths import parse_laws
    from usv_salvage.salvage import PaperSalvageController, SalvageParams
    from usv_salvage.scenarios import load_scenario

    assert "plos-adaptive" in LAW_NAMES and check_law_name("plos-adaptive") == "plos-adaptive"
    assert parse_laws("los,plos-adaptive") == ("los", "plos-adaptive")
    args = build_parser().parse_args(["run", "path-dubins", "--guidance", "plos-adaptive"])
    assert args.guidance == "plos-adaptive"
    text = (
        'name = "pa"\nkind = "path"\nduration_s = 10.0\n[vessel]\npreset = "paper-sim"\n'
        '[path]\ntype = "line"\nstart = [0.0, 0.0]\nend = [500.0, 0.0]\n'
        '[guidance]\nlaw = "plos-adaptive"\n[guidance.plos-adaptive]\nhorizon_fraction = 0.2\n'
    )
    (tmp_path / "pa.toml").write_text(text)
    sc = load_scenario(tmp_path / "pa.toml")
    from usv_salvage.scenarios import run_scenario

    assert run_scenario(sc).summary["guidance"] == "plos-adaptive"
    (tmp_path / "bad.toml").write_text(text.replace("horizon_fraction", "horizon_fractoin"))
    with pytest.raises(ScenarioError, match="horizon_fractoin"):
        run_scenario(load_scenario(tmp_path / "bad.toml"))
    ctl = PaperSalvageController(PAPER_SIM, SalvageParams(), TABLE1_GAINS, "plos-adaptive")
    assert ctl.rapid.law_name == "plos-adaptive"
    with pytest.raises(ParameterError, match="horizon_fraction"):
        make_guidance("plos-adaptive", PAPER_SIM, TABLE1_GAINS, horizon_fraction=0.0)


def test_heldout_summary_of_our_law_alone():
    """`heldout --laws plos-adaptive` (to compare with baselines run elsewhere) summarises."""
    from usv_salvage.guidance.heldout import summarise

    rows = [{"case": "c", "law": "plos-adaptive", "cte_rmse_m": 1.0, "reached_end": True,
             "family": "arc", "speed_mps": 2.0, "offset_m": 0.0}]
    s = summarise(rows, ["plos-adaptive"])
    assert s["wins"] == {"plos-adaptive": 1} and math.isnan(s["ours_ratio_max"])
