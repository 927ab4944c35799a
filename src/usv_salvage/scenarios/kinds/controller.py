"""Kind "controller": track a commanded heading and speed (Figs. 12-13).

    [command]
    speed = { type = "constant", value = 1.0 }              # m/s
    heading = { type = "sine", amplitude = 1.0, omega_radps = 0.01 }   # rad
    metrics_after_s = 100.0     # steady-state window for the summary
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.reference import ReferenceTracking, Signal
from usv_salvage.scenarios.base import Scenario, register_kind
from usv_salvage.scenarios.fields import Section
from usv_salvage.sim import Environment, SimResult


def read_signal(sec: Section) -> Signal:
    kind = sec.string("type", "constant", choices=("constant", "sine", "step"))
    sig = Signal(
        type=kind,
        value=sec.number("value", 0.0),
        amplitude=sec.number("amplitude", 0.0),
        omega_radps=sec.number("omega_radps", 0.0),
        step_time_s=sec.number("step_time_s", 0.0, min_value=0.0),
        step_value=sec.number("step_value", 0.0),
    )
    sec.finish()
    return sig


def read_command(scenario: Scenario) -> tuple[Signal, Signal, float]:
    sec = scenario.section("command")
    speed = read_signal(sec.section("speed"))
    heading = read_signal(sec.section("heading"))
    after = sec.number("metrics_after_s", 100.0, min_value=0.0)
    sec.finish()
    return speed, heading, after


def controller_summary(result: SimResult, after_s: float) -> dict[str, Any]:
    mask = result.after(after_s)
    if not mask.any():
        mask = np.ones(len(result), dtype=bool)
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
        "duration_s": float(result.time_s[-1] + (result.time_s[1] - result.time_s[0])),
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
        return controller_summary(result, read_command(scenario)[2])
