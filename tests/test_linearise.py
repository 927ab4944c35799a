"""The closed loop linearised about straight motion (guidance.linearise): the issue's eigenvalues,
agreement with simulation on which settings are stable, any vessel model kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_salvage.errors import ParameterError
from usv_salvage.guidance import linearise_closed_loop, make_guidance
from usv_salvage.guidance.closed_loop import run_closed_loop
from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM, TABLE1_GAINS
from usv_salvage.paths import LinePath
from usv_salvage.types import VesselState


def lin(name: str, speed: float, vessel=PAPER_SIM, **kw):
    return linearise_closed_loop(make_guidance(name, vessel, TABLE1_GAINS, **kw), vessel, TABLE1_GAINS, speed)


def test_los_13_m_at_5_mps_has_the_issues_unstable_pair():
    res = lin("los", 5.0, lookahead_m=13.0)
    dom = res.dominant_1ps
    assert dom.real == pytest.approx(0.0095, abs=5e-4)
    assert abs(dom.imag) == pytest.approx(0.089, abs=2e-3)
    assert not res.stable and res.equilibrium_residual < 1e-12
    # The boat is port-starboard symmetric: the loop splits, and the unstable pair is lateral.
    assert res.asymmetry < 1e-9
    assert res.lateral_spectral_abscissa_1ps == pytest.approx(dom.real, abs=1e-9)


def test_los_13_m_loses_stability_between_2_and_3_mps():
    assert lin("los", 2.0, lookahead_m=13.0).stable
    assert not lin("los", 3.0, lookahead_m=13.0).stable


def _envelope_rate(name: str, speed: float, y0: float, duration: float, **kw) -> float:
    """Growth rate [1/s] of |y_e| in simulation from a small offset with the vessel at speed:
    log of the envelope over the last 150 s against that over 100-250 s."""
    line = LinePath((-100.0, 0.0), (speed * duration + 1000.0, 0.0))
    law = make_guidance(name, PAPER_SIM, TABLE1_GAINS, **kw)
    run = run_closed_loop(law, line, PAPER_SIM, TABLE1_GAINS, VesselState(0.0, y0, 0.0, speed),
                          duration, speed)
    e = np.abs(run.cross_track_m)
    t = run.time_s
    early = e[(t >= 100.0) & (t < 250.0)].max()
    late = e[t >= duration - 150.0].max()
    return math.log(late / early) / (duration - 250.0)


@pytest.mark.parametrize("name,speed,kw", [
    ("los", 2.0, {"lookahead_m": 13.0}),
    ("los", 3.0, {"lookahead_m": 13.0}),
    ("los", 5.0, {"lookahead_m": 13.0}),
    ("los", 5.0, {"lookahead_m": 80.0}),
    ("plos-adaptive", 5.0, {}),
])
def test_linearisation_and_simulation_agree_on_stability(name, speed, kw):
    res = lin(name, speed, **kw)
    rate = _envelope_rate(name, speed, 0.05, 700.0, **kw)
    assert (rate < 0.0) == res.stable, f"{name} {kw} at {speed} m/s: simulated rate {rate:+.4f} 1/s"
    if name == "los":
        # The envelope follows the slowest lateral mode (small amplitudes: linear regime).
        assert rate == pytest.approx(res.lateral_spectral_abscissa_1ps, abs=0.0025)


def test_plos_adaptive_is_stable_where_its_los_core_alone_is_not():
    # Its lookahead is designed from the boat, so even its core (no prediction) is stable; the
    # paper's 13 m lookahead is not.
    res = lin("plos-adaptive", 5.0)
    assert res.stable and res.equilibrium_residual < 1e-9
    assert res.lateral_spectral_abscissa_1ps < -0.005
    assert len(res.state_names) == res.jacobian.shape[0]


def test_works_for_another_vessel():
    res = lin("los", 1.5, vessel=PAPER_EXPERIMENT, lookahead_m=13.0)
    assert res.equilibrium_residual < 1e-9 and res.asymmetry < 1e-9
    assert np.all(np.isfinite(res.multipliers))


def test_speed_the_boat_cannot_hold_is_a_clear_error():
    with pytest.raises(ParameterError, match="speed_mps"):
        lin("los", 30.0)
    with pytest.raises(ParameterError, match="speed_mps"):
        lin("los", -1.0)
