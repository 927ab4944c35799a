"""`PredictiveSalvageController`: the default mission controller for a real boat and for
simulation, a thin validated wrapper around the compiled `kernels.mission_step`.

    ctrl = PredictiveSalvageController(vessel, MissionSettings(workspace_radius_m=6.25))
    out = ctrl.update(t_s, nav, bearing_rad, range_m)        # -> ControlOutput
    send(out.propellers.n_left_rps, out.propellers.n_right_rps)

The same object is the simulator's `ControlSystem` (`reset()`, `step(obs, dt_s)`); the compiled
mission loop of campaigns (`usv_salvage.batch.mission`) runs the very same kernel on the same
state arrays, so a single run and a campaign row agree exactly (tested).

Input contract: the one of `salvage.inputs` (`CheckedController`, shared with the published
STT, `PaperSalvageController`): time, own navigation and the observation are checked before
any state changes; own navigation or time that cannot be used (not a real number, NaN/inf,
outside the vessel's plausibility bounds, an interval outside [min_dt_s, max_dt_s]) raises
`MeasurementError` and changes nothing but the documented clock re-base (send `STOP`); a
target observation that cannot be a measurement is rejected (`diagnostics["reject_code"]`,
`last_rejection`, codes `inputs.REJECT_CODES`; 5 = the kernel's estimator gate), never raised.
A non-finite or out-of-range output would be a bug: the controller resets before it
propagates. The construction compiles (or loads) `mission_step` and every kernel `update`
reaches (`salvage.warmup`; `warm_up=False` defers it to `warm_up()`). Bearings: "global"
(CCW from east), "body" (CCW from the bow), "body_cw".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usv_salvage.errors import MeasurementError, ParameterError
from usv_salvage.salvage.inputs import (
    REJECT_CODES,
    CheckedController,
    ControlClock,
    InputLimits,
    ObservationCheck,
)
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.kernels import mission_step
from usv_salvage.salvage.mission.settings import DerivedSettings, MissionSettings, derive
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState

__all__ = ["PHASE_NAMES", "REJECT_CODES", "PredictiveSalvageController"]

PHASE_NAMES = ("waiting", "rapid_approach", "braking", "terminal_tracking", "holding", "target_lost")


class PredictiveSalvageController(CheckedController):
    """Find, approach and hold a floating target with the predictive planner (module docstring
    of `salvage.mission.kernels`); hull contact is a constraint of every manoeuvre. `update` /
    `step` (input checks, reset on an internal failure) from `inputs.CheckedController`."""

    STOP = PropellerCommand(0.0, 0.0, False)
    name = "predictive"

    def __init__(self, vessel: Any, settings: MissionSettings | None = None, dt_s: float = 0.1, *,
                 warm_up: bool = True) -> None:
        if settings is None:
            raise ParameterError("settings", None, "a MissionSettings with at least the arm's "
                                 "workspace_radius_m (or build it from a boat: "
                                 "SalvageController.from_boat(...))", "salvage")
        if not isinstance(settings, MissionSettings):
            raise ParameterError("settings", settings, "a MissionSettings", "salvage")
        self.vessel = vessel
        self.settings = settings
        self.derived: DerivedSettings = derive(vessel, self.settings, dt_s)
        self.q = self.derived.as_array()
        self.p = vessel.as_array()
        self.dt_s = float(dt_s)
        self.limits = InputLimits.for_controller(vessel, settings)
        self.clock = ControlClock.for_params(settings)
        self._default_frame = settings.bearing_frame
        self.cs = LY.initial_state()
        self.out = np.zeros(LY.N_OUT)
        self.reset()
        # Seconds the construction spent compiling / loading kernels (0.0 once done in this
        # process); also logged at INFO on the "usv_salvage.salvage" logger.
        self.warm_up_s = self.warm_up() if warm_up else 0.0

    def warm_up(self) -> float:
        """Compile (or load from the cache) every kernel `update` can reach, by running a
        throwaway copy of this controller through a short synthetic mission; once per process
        and vessel kind (later calls return at once). Leaves this controller untouched. Returns
        the seconds it took (0.0 if already done). Called by the construction unless
        warm_up=False."""
        from usv_salvage.salvage.warmup import warm_up_controller

        return warm_up_controller(self)

    @classmethod
    def from_boat(cls, boat: Any, **kw: Any) -> Any:
        """The controller for a boat: a preset name, a DIR written by `onboard`, a boat.toml or a
        `BoatConfig`. Its [salvage] section holds `MissionSettings` fields (workspace_radius_m at
        least); `controller = "paper"` there gives the published STT instead
        (`salvage.PaperSalvageController`, with the boat's gains and `SalvageParams` fields)."""
        from usv_salvage.boat import load_boat

        cfg = load_boat(boat)
        values = dict(cfg.salvage)
        choice = values.pop("controller", "predictive")
        if choice == "paper":
            from usv_salvage.salvage.controller import SalvageController as Paper
            from usv_salvage.salvage.params import SalvageParams

            try:
                params = SalvageParams.from_mapping(values)
            except ParameterError as exc:
                raise ParameterError(f"salvage.{exc.field}", exc.value, exc.expected, cfg.source) from None
            return Paper(cfg.vessel, params, gains=cfg.gains, **kw)
        if choice != "predictive":
            raise ParameterError("salvage.controller", choice, "'predictive' or 'paper'", cfg.source)
        try:
            settings = MissionSettings.from_mapping(values)
        except ParameterError as exc:
            raise ParameterError(f"salvage.{exc.field}", exc.value, exc.expected, cfg.source) from None
        return cls(cfg.vessel, settings, **kw)

    # --- state ---------------------------------------------------------------------------------

    def reset(self) -> None:
        self.cs[:] = LY.initial_state()
        self.out[:] = 0.0
        self.clock.reset()
        self.last_rejection: MeasurementError | None = None
        self.last_output: ControlOutput | None = None

    @property
    def phase(self) -> str:
        return PHASE_NAMES[int(self.cs[LY.CS_PHASE])]

    # --- the control period (the entry points `update` and `step`: inputs.CheckedController) --

    def _period(self, t_s: float, dt_s: float, nav: VesselState, obs: ObservationCheck
                ) -> ControlOutput:
        has = obs.valid
        b, rg = (obs.bearing_rad, obs.range_m) if has else (0.0, 0.0)
        mission_step(self.cs, self.q, self.p, t_s, nav.x_m, nav.y_m, nav.psi_rad, nav.u_mps,
                     nav.v_mps, nav.r_radps, has, b, rg, dt_s, self.out)
        o = self.out
        kernel_code = int(o[LY.OUT_REJECT])
        reject = obs.code or kernel_code
        self.last_rejection = obs.error
        if kernel_code == 5:
            self.last_rejection = MeasurementError("target", (b, rg), "within the estimator's gate")
        diag = {name: float(o[i]) for i, name in enumerate(LY.OUT_NAMES[5:], start=5)}
        diag["reject_code"] = float(reject)
        diag["obs_rejected"] = 1.0 if reject else 0.0
        return ControlOutput(PropellerCommand(float(o[LY.OUT_NL]), float(o[LY.OUT_NR]), bool(o[LY.OUT_SAT])),
                             float(o[LY.OUT_PSI_D]), float(o[LY.OUT_U_D]),
                             PHASE_NAMES[int(o[LY.OUT_PHASE])], diag)
