"""The simulation loop: separate from the vessel model it integrates and the system it runs.

Each control period k (time t_k = k dt):
1. the system observes the vessel (and, if there is one, the target as perception reports it);
2. it returns propeller commands (ControlOutput);
3. the actuator block saturates and rate-limits them (eqs. 30-31) from the previous actual speeds;
4. the plant is integrated over [t_k, t_k + dt] with those speeds held, in RK4 sub-steps.
Row k of the result holds the state at t_k, what the system asked for at t_k and the propeller
speeds actually applied over the period.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from usv_salvage.errors import ParameterError
from usv_salvage.model import DEFAULT_PLANT_SUBSTEP_S, actuate_propeller, advance_state
from usv_salvage.sim.environment import Environment
from usv_salvage.sim.result import SimResult
from usv_salvage.types import ControlOutput, VesselState
from usv_salvage.vessels import Vessel


@dataclass(frozen=True)
class Observation:
    """What the control system sees at one control period."""

    t_s: float
    vessel: VesselState
    target_bearing_rad: float | None = None
    target_range_m: float | None = None

    @property
    def target_seen(self) -> bool:
        return self.target_bearing_rad is not None and self.target_range_m is not None


class ControlSystem(Protocol):
    """Anything the loop can run: a controller with a reference, guidance + controller, STT."""

    def reset(self) -> None: ...

    def step(self, obs: Observation, dt_s: float) -> ControlOutput: ...


@dataclass(frozen=True)
class VesselPlant:
    """The vessel model plus its integrator settings (a const description; state lives outside)."""

    vessel: Vessel
    substep_s: float = DEFAULT_PLANT_SUBSTEP_S

    def __post_init__(self) -> None:
        if not (math.isfinite(self.substep_s) and self.substep_s > 0.0):
            raise ParameterError("substep_s", self.substep_s, "a finite number > 0", "plant")

    def substeps(self, dt_s: float) -> int:
        return max(1, int(math.ceil(dt_s / self.substep_s - 1e-9)))

    def advance(self, state: np.ndarray, n_left_rps: float, n_right_rps: float, dt_s: float,
                env: Environment, p: np.ndarray | None = None) -> np.ndarray:
        p = self.vessel.as_array() if p is None else p
        out = np.empty(6)
        advance_state(np.asarray(state, dtype=float), n_left_rps, n_right_rps, p,
                      env.current_x_mps, env.current_y_mps, dt_s, self.substeps(dt_s), out)
        return out


def simulate(
    system: ControlSystem,
    plant: VesselPlant,
    initial: VesselState,
    duration_s: float,
    dt_s: float = 0.1,
    environment: Environment | None = None,
    rng: np.random.Generator | None = None,
    initial_propellers_rps: tuple[float, float] = (0.0, 0.0),
    meta: dict | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run `system` in closed loop with `plant` for `duration_s` at control period `dt_s`."""
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ParameterError("duration_s", duration_s, "a finite number > 0", "simulate")
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ParameterError("dt_s", dt_s, "a finite number > 0", "simulate")
    env = environment if environment is not None else Environment()
    n_steps = int(round(duration_s / dt_s))
    p = plant.vessel.as_array()
    n_sub = plant.substeps(dt_s)

    time_s = np.arange(n_steps) * dt_s
    states = np.empty((n_steps, 6))
    n_cmd = np.empty((n_steps, 2))
    n_act = np.empty((n_steps, 2))
    psi_d = np.empty(n_steps)
    u_d = np.empty(n_steps)
    target_xy = np.full((n_steps, 2), np.nan) if env.target is not None else None
    phases: list[str] = []
    diag: dict[str, np.ndarray] = {}

    x = initial.as_array()
    n_l, n_r = (float(initial_propellers_rps[0]), float(initial_propellers_rps[1]))
    system.reset()
    for k in range(n_steps):
        t = float(time_s[k])
        states[k] = x
        vessel_state = VesselState.from_array(x)
        seen = env.observe_target(t, x[0], x[1], rng)
        if env.target is not None:
            target_xy[k] = env.target.position(t)  # type: ignore[index]
        obs = Observation(t, vessel_state, *(seen if seen is not None else (None, None)))
        out = system.step(obs, dt_s)
        cmd_l, cmd_r = out.propellers.n_left_rps, out.propellers.n_right_rps
        if not (math.isfinite(cmd_l) and math.isfinite(cmd_r)):
            raise FloatingPointError(f"t = {t:.2f} s: the control system returned a non-finite "
                                     f"propeller command ({cmd_l}, {cmd_r})")
        n_l = actuate_propeller(cmd_l, n_l, p, dt_s)
        n_r = actuate_propeller(cmd_r, n_r, p, dt_s)
        n_cmd[k] = (cmd_l, cmd_r)
        n_act[k] = (n_l, n_r)
        psi_d[k] = out.psi_d_rad
        u_d[k] = out.u_d_mps
        phases.append(out.phase)
        for key, value in out.diagnostics.items():
            col = diag.get(key)
            if col is None:
                col = diag[key] = np.full(n_steps, np.nan)
            col[k] = value
        advance_state(x, n_l, n_r, p, env.current_x_mps, env.current_y_mps, dt_s, n_sub, x)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"t = {t + dt_s:.2f} s: the vessel state became non-finite "
                                     f"({x.tolist()}); the plant sub-step {plant.substep_s} s "
                                     "may be too long for this vessel")
        if progress is not None:
            progress(k + 1, n_steps)
    return SimResult(
        time_s=time_s,
        states=states,
        n_cmd_rps=n_cmd,
        n_act_rps=n_act,
        psi_d_rad=psi_d,
        u_d_mps=u_d,
        phase=np.array(phases, dtype=object),
        diagnostics=diag,
        target_xy_m=target_xy,
        meta=dict(meta or {}),
    )
