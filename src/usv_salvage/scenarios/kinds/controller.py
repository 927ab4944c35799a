"""Kind "controller": track a commanded heading and speed (Figs. 12-13).

    [command]
    speed = { type = "constant", value = 1.0 }              # m/s
    heading = { type = "sine", amplitude = 1.0, omega_radps = 0.01 }   # rad
    metrics_after_s = 100.0     # steady-state window for the summary (default 100 s, or the
                                # whole run when it is shorter)

Bounds: heading values and amplitudes |.| <= 1e4 rad, speed ones within the vessel's speed bound
(2 x its top speed), |omega_radps| below the Nyquist rate pi / dt_control_s, step_time_s and
metrics_after_s inside the run (a window past the end would report a "perfect" empty one).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.limits import ANGLE_LIMIT_RAD, StateLimits
from usv_salvage.reference import ReferenceTracking, Signal
from usv_salvage.scenarios.base import Scenario, register_kind
from usv_salvage.scenarios.fields import Section
from usv_salvage.sim import Environment, SimResult


def read_signal(sec: Section, scenario: Scenario | None = None, bound: float = ANGLE_LIMIT_RAD,
                why: str = "") -> Signal:
    """A reference signal; with a `scenario`, its values are bounded by `bound` (|.|), its
    frequency by the Nyquist rate and its step time by the duration."""
    kind = sec.string("type", "constant", choices=("constant", "sine", "step"))
    if scenario is None:
        nyquist = duration = None
    else:
        nyquist, duration = math.pi / scenario.dt_control_s, scenario.duration_s
    sig = Signal(
        type=kind,
        value=sec.number("value", 0.0, max_abs=bound, why=why),
        amplitude=sec.number("amplitude", 0.0, max_abs=bound, why=why),
        omega_radps=sec.number("omega_radps", 0.0, max_abs=nyquist,
                               why="the Nyquist rate pi / dt_control_s"),
        step_time_s=sec.number("step_time_s", 0.0, min_value=0.0, max_value=duration,
                               why="duration_s"),
        step_value=sec.number("step_value", 0.0, max_abs=bound, why=why),
    )
    sec.finish()
    return sig


def read_command(scenario: Scenario) -> tuple[Signal, Signal, float]:
    sec = scenario.section("command")
    speed_bound = StateLimits.for_vessel(scenario.vessel).speed_mps
    speed = read_signal(sec.section("speed"), scenario, speed_bound,
                        f"2 x the top speed of vessel {scenario.vessel.name!r}")
    heading = read_signal(sec.section("heading"), scenario)
    n_steps = max(1, int(round(scenario.duration_s / scenario.dt_control_s)))
    last_sample_s = (n_steps - 1) * scenario.dt_control_s
    # The default window starts at 100 s (the paper's steady state), or covers the whole run
    # when the run is shorter; an explicit window past the end is an error.
    default_after = 100.0 if last_sample_s >= 100.0 else 0.0
    after = sec.number("metrics_after_s", default_after, min_value=0.0)
    if after > last_sample_s + 1e-9:
        raise sec.error("metrics_after_s", f"expected a time <= {last_sample_s:g} s (the last sample of "
                        f"the run, duration_s = {scenario.duration_s:g}): the window after {after!r} s "
                        "would be empty")
    sec.finish()
    return speed, heading, after


def controller_summary(result: SimResult, after_s: float, dt_s: float | None = None) -> dict[str, Any]:
    mask = result.after(after_s)
    if not mask.any():   # read_command refuses such a window; a direct call gets the whole run
        mask = np.ones(len(result), dtype=bool)
    dt = float(result.time_s[1] - result.time_s[0]) if len(result) > 1 else float(dt_s or 0.0)
    e_psi = result.diagnostics["heading_error_rad"][mask]
    e_u = result.diagnostics["speed_error_mps"][mask]
    n_sum = result.n_act_rps[mask].sum(axis=1)
    n_final = result.n_act_rps[-1]
    return {
        "heading_error_max_rad": float(np.max(np.abs(e_psi))),
        "heading_error_rms_rad": float(np.sqrt(np.mean(e_psi**2))),
        "speed_final_mps": float(result.u_mps[-1]),
        "speed_error_max_mps": float(np.max(np.abs(e_u))),
        "propeller_sum_std_rps": float(np.std(n_sum)),
        "propeller_final_rps": [float(n_final[0]), float(n_final[1])],
        "propellers_opposite": bool(n_final[0] * n_final[1] < 0.0),
        "metrics_after_s": after_s,
        "duration_s": float(result.time_s[-1] + dt),
    }


@register_kind("controller")
class ControllerKind:
    sections = ("command",)

    def validate(self, scenario: Scenario) -> None:
        read_command(scenario)

    def build(self, scenario: Scenario) -> ReferenceTracking:
        speed, heading, _ = read_command(scenario)
        return ReferenceTracking(HeadingSpeedController(scenario.vessel, scenario.gains),
                                 heading, speed)

    def environment(self, scenario: Scenario) -> Environment:
        return scenario.environment

    def summarize(self, scenario: Scenario, result: SimResult) -> dict[str, Any]:
        return controller_summary(result, read_command(scenario)[2], scenario.dt_control_s)
