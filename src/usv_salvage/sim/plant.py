"""The plant interface: what the simulation loop, tuning and campaigns drive.

A plant is anything with these two methods (`Plant`, a `typing.Protocol`; no base class needed):

    reset(state, propellers_rps) -> None
        start a run from `state` (length-6 array: x_m, y_m, psi_rad, u_mps, v_mps, r_radps in
        the package frame: x east, y north, psi counter-clockwise from east, u forward, v to
        port, r > 0 turning to port) with the propellers turning at `propellers_rps` = (left,
        right) r/s;
    step(t_s, n_left_cmd_rps, n_right_cmd_rps, dt_s, environment) -> (state, n_left_rps, n_right_rps)
        apply the propeller commands of the control period [t_s, t_s + dt_s] (left = port) through
        the plant's own actuators, integrate over the period in the water of `environment`
        (`sim.Environment`: `current_at(t_s)`, the water's velocity over ground with any gust), and
        return the state at t_s + dt_s and the propeller speeds actually applied over the
        period. The loop copies the returned state, so a plant may return its own buffer.
        A plant raises FloatingPointError (e.g. `errors.DivergenceError`) when its state stops
        being finite.

The plant owns its state between `reset` and the end of a run; the loop calls `reset` before
every run, so one plant object serves many runs one after another (not concurrently). A plant
used by `tune --workers N` or a campaign is pickled to the worker processes.

`VesselPlant` is the package's own: a vessel model (`usv_salvage.vessels`) through the compiled
actuator block (`actuate_propeller`: saturation, lag, rate limit) and RK4 integrator. Any other
simulator (a 6-DOF code, a hardware-in-the-loop bridge, the test plants of tests/plants/) plugs
into `simulate`, `tune` and the scenario and mission runners through the same two methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from usv_salvage.errors import DivergenceError, ParameterError
from usv_salvage.model import DEFAULT_PLANT_SUBSTEP_S, actuate_propeller, advance_state, carry_with_water
from usv_salvage.sim.environment import Environment
from usv_salvage.vessels import Vessel


@runtime_checkable
class Plant(Protocol):
    """The step contract of the module docstring."""

    def reset(self, state: np.ndarray, propellers_rps: tuple[float, float]) -> None: ...

    def step(self, t_s: float, n_left_cmd_rps: float, n_right_cmd_rps: float, dt_s: float,
             environment: Environment) -> tuple[np.ndarray, float, float]: ...


def check_plant(plant: object) -> Plant:
    """`plant` if it has the two methods of the contract, else a ParameterError naming them."""
    missing = [m for m in ("reset", "step") if not callable(getattr(plant, m, None))]
    if missing:
        raise ParameterError("plant", type(plant).__name__,
                             f"an object with reset(state, propellers_rps) and step(t_s, "
                             f"n_left_cmd_rps, n_right_cmd_rps, dt_s, environment) (missing: "
                             f"{', '.join(missing)}; see usv_salvage.sim.plant)", "plant")
    return plant  # type: ignore[return-value]


def load_plant(spec: str, args: tuple | list = ()) -> Plant:
    """A plant from "MODULE:CALLABLE": CALLABLE(*args) must return a plant (how the CLI and the
    campaign workers build a user's own simulator). Errors name the spec."""
    import importlib

    module_name, _, attr = str(spec).partition(":")
    if not module_name or not attr:
        raise ParameterError("plant", spec, "MODULE:CALLABLE (e.g. mysim.plants:make_plant)", "plant")
    try:
        factory = importlib.import_module(module_name)
        for part in attr.split("."):
            factory = getattr(factory, part)
    except (ImportError, AttributeError) as exc:
        raise ParameterError("plant", spec, f"an importable MODULE:CALLABLE ({exc})", "plant") from None
    return check_plant(factory(*args))


@dataclass(frozen=True)
class VesselPlant:
    """A vessel model plus its integrator settings, as a `Plant`.

    The description (vessel, sub-step) is frozen; the run's state (pose, velocities, propeller
    speeds) lives in private buffers that `reset` sets and `step` advances in place.
    """

    vessel: Vessel
    substep_s: float = DEFAULT_PLANT_SUBSTEP_S
    _p: np.ndarray = field(init=False, repr=False, compare=False)
    _x: np.ndarray = field(init=False, repr=False, compare=False)
    _n: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.substep_s) and self.substep_s > 0.0):
            raise ParameterError("substep_s", self.substep_s, "a finite number > 0", "plant")
        object.__setattr__(self, "_p", self.vessel.as_array())
        object.__setattr__(self, "_x", np.zeros(6))
        object.__setattr__(self, "_n", np.zeros(2))

    def substeps(self, dt_s: float) -> int:
        return max(1, int(math.ceil(dt_s / self.substep_s - 1e-9)))

    def advance(self, state: np.ndarray, n_left_rps: float, n_right_rps: float, dt_s: float,
                env: Environment, p: np.ndarray | None = None) -> np.ndarray:
        """The state after dt_s with these propeller speeds held (no actuator block, no run state)."""
        p = self._p if p is None else p
        out = np.empty(6)
        advance_state(np.asarray(state, dtype=float), n_left_rps, n_right_rps, p,
                      env.current_x_mps, env.current_y_mps, dt_s, self.substeps(dt_s), out)
        return out

    def reset(self, state: np.ndarray, propellers_rps: tuple[float, float] = (0.0, 0.0)) -> None:
        self._x[:] = np.asarray(state, dtype=float)
        self._n[0] = float(propellers_rps[0])
        self._n[1] = float(propellers_rps[1])

    def step(self, t_s: float, n_left_cmd_rps: float, n_right_cmd_rps: float, dt_s: float,
             environment: Environment) -> tuple[np.ndarray, float, float]:
        p = self._p
        n_l = actuate_propeller(n_left_cmd_rps, self._n[0], p, dt_s)
        n_r = actuate_propeller(n_right_cmd_rps, self._n[1], p, dt_s)
        self._n[0] = n_l
        self._n[1] = n_r
        x = self._x
        cur_x, cur_y = environment.current_at(t_s)
        advance_state(x, n_l, n_r, p, cur_x, cur_y, dt_s, self.substeps(dt_s), x)
        next_x, next_y = environment.current_at(t_s + dt_s)
        carry_with_water(x, next_x - cur_x, next_y - cur_y)
        if not np.all(np.isfinite(x)):
            raise DivergenceError(f"t = {t_s + dt_s:.2f} s: the vessel state became non-finite "
                                  f"({x.tolist()}); the plant sub-step {self.substep_s} s "
                                  "may be too long for this vessel")
        return x, n_l, n_r
