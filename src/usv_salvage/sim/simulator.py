"""The simulation loop: separate from the plant it drives and the system it runs.

Each control period k (time t_k = k dt):
1. the system observes the vessel (and, if there is one, the target as perception reports it);
2. it returns propeller commands (ControlOutput);
3. the plant (`sim.plant.Plant`; the package's `VesselPlant`: the actuator block saturates,
   lags and rate-limits the commands (eqs. 30-31) from the previous actual speeds, then the
   vessel model is integrated over [t_k, t_k + dt] with those speeds held, in RK4 sub-steps)
   returns the next state and the propeller speeds it applied.
Row k of the result holds the state at t_k, what the system asked for at t_k and the propeller
speeds actually applied over the period.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from usv_salvage.errors import DivergenceError, ParameterError
from usv_salvage.model import DEFAULT_PLANT_SUBSTEP_S  # noqa: F401 - re-exported
from usv_salvage.sim.environment import Environment
from usv_salvage.sim.plant import Plant, VesselPlant, check_plant  # noqa: F401 - VesselPlant re-exported
from usv_salvage.sim.result import SimResult
from usv_salvage.types import ControlOutput, VesselState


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


def simulate(
    system: ControlSystem,
    plant: Plant,
    initial: VesselState,
    duration_s: float,
    dt_s: float = 0.1,
    environment: Environment | None = None,
    rng: np.random.Generator | None = None,
    initial_propellers_rps: tuple[float, float] = (0.0, 0.0),
    meta: dict | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run `system` in closed loop with `plant` (any `sim.Plant`, e.g. `VesselPlant(vessel)`) for
    `duration_s` at control period `dt_s`."""
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ParameterError("duration_s", duration_s, "a finite number > 0", "simulate")
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ParameterError("dt_s", dt_s, "a finite number > 0", "simulate")
    env = environment if environment is not None else Environment()
    check_plant(plant)
    n_steps = int(round(duration_s / dt_s))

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
    plant.reset(x.copy(), (float(initial_propellers_rps[0]), float(initial_propellers_rps[1])))
    system.reset()
    for k in range(n_steps):
        t = float(time_s[k])
        states[k] = x
        vessel_state = VesselState.from_array(x)
        seen = env.observe_target(t, x[0], x[1], rng, x[2])
        if env.target is not None:
            target_xy[k] = env.target.position(t)  # type: ignore[index]
        obs = Observation(t, vessel_state, *(seen if seen is not None else (None, None)))
        out = system.step(obs, dt_s)
        cmd_l, cmd_r = out.propellers.n_left_rps, out.propellers.n_right_rps
        if not (math.isfinite(cmd_l) and math.isfinite(cmd_r)):
            raise DivergenceError(f"t = {t:.2f} s: the control system returned a non-finite "
                                     f"propeller command ({cmd_l}, {cmd_r})")
        x_next, n_l, n_r = plant.step(t, cmd_l, cmd_r, dt_s, env)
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
        x = np.array(x_next, dtype=float)
        if x.shape != (6,) or not np.all(np.isfinite(x)):
            raise DivergenceError(f"t = {t + dt_s:.2f} s: the plant returned a non-finite or "
                                  f"malformed state ({x.tolist()}); expected 6 finite numbers")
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
