"""`PredictiveSalvageController`: the default mission controller for a real boat and for
simulation, a thin validated wrapper around the compiled `kernels.mission_step`.

    ctrl = PredictiveSalvageController(vessel, MissionSettings(workspace_radius_m=6.25))
    out = ctrl.update(t_s, nav, bearing_rad, range_m)        # -> ControlOutput
    send(out.propellers.n_left_rps, out.propellers.n_right_rps)

The same object is the simulator's `ControlSystem` (`reset()`, `step(obs, dt_s)`); the compiled
mission loop of campaigns (`usv_salvage.batch.mission`) runs the very same kernel on the same
state arrays, so a single run and a campaign row agree exactly (tested).

Input contract (as `salvage.SalvageController`): own navigation x, y, psi, u, v, r (over-ground
body-frame velocities) must be finite, else `MeasurementError` is raised and nothing changes
(send `STOP`); the control interval must be in (0, max_dt_s]. A target observation that cannot
be a measurement (NaN/inf, a bearing without a range, a range outside [0, max_range_m]) is
rejected: treated as missing and reported (`diagnostics["reject_code"]`, `last_rejection`),
never raised. Bearings: "global" (CCW from east), "body" (CCW from the bow), "body_cw".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usv_salvage.angles import wrap_angle
from usv_salvage.errors import MeasurementError, ParameterError
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.salvage.mission.kernels import mission_step
from usv_salvage.salvage.mission.settings import BEARING_FRAMES, DerivedSettings, MissionSettings, derive
from usv_salvage.types import ControlOutput, PropellerCommand

PHASE_NAMES = ("waiting", "rapid_approach", "braking", "terminal_tracking", "holding", "target_lost")
REJECT_CODES = {
    0: "accepted (or no observation)",
    1: "bearing and range must come together",
    2: "bearing not finite",
    3: "range not finite",
    4: "range out of [0, max_range_m]",
    5: "outlier (estimator gate)",
}
_NAV_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


def _finite(value: Any) -> bool:
    return (not isinstance(value, bool)) and isinstance(value, int | float | np.floating) \
        and math.isfinite(float(value))


class PredictiveSalvageController:
    """Find, approach and hold a floating target with the predictive planner (module docstring
    of `salvage.mission.kernels`); hull contact is a constraint of every manoeuvre."""

    STOP = PropellerCommand(0.0, 0.0, False)
    name = "predictive"

    def __init__(self, vessel: Any, settings: MissionSettings | None = None, dt_s: float = 0.1) -> None:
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
        self.cs = LY.initial_state()
        self.out = np.zeros(LY.N_OUT)
        self.reset()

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
        self.last_rejection: MeasurementError | None = None
        self.last_output: ControlOutput | None = None
        self._t_prev: float | None = None

    @property
    def phase(self) -> str:
        return PHASE_NAMES[int(self.cs[LY.CS_PHASE])]

    # --- entry points --------------------------------------------------------------------------

    def step(self, obs: Any, dt_s: float) -> ControlOutput:
        """ControlSystem interface: the Observation's bearing is global (simulator contract)."""
        return self._step(obs.t_s, obs.vessel, obs.target_bearing_rad, obs.target_range_m, dt_s,
                          "global")

    def update(self, t_s: float, nav: Any, bearing_rad: float | None = None,
               range_m: float | None = None, *, dt_s: float | None = None,
               bearing_frame: str | None = None) -> ControlOutput:
        """One control period for a real boat (see the module docstring)."""
        if not _finite(t_s):
            raise MeasurementError("t_s", t_s, "a finite time stamp")
        frame = self.settings.bearing_frame if bearing_frame is None else bearing_frame
        if frame not in BEARING_FRAMES:
            raise MeasurementError("bearing_frame", frame, f"one of {list(BEARING_FRAMES)}")
        if dt_s is None:
            dt_s = self.settings.nominal_dt_s if self._t_prev is None else float(t_s) - self._t_prev
        return self._step(float(t_s), nav, bearing_rad, range_m, dt_s, frame)

    # --- the period ----------------------------------------------------------------------------

    def _nav(self, t_s: float, nav: Any, dt_s: Any) -> tuple[float, ...]:
        values = []
        for name in _NAV_FIELDS:
            value = getattr(nav, name, None)
            if not _finite(value):
                raise MeasurementError(f"nav.{name}", value, "a finite number")
            values.append(float(value))
        if not (_finite(dt_s) and 0.0 < float(dt_s) <= self.settings.max_dt_s):
            if self._t_prev is None or t_s > self._t_prev:
                self._t_prev = t_s
            raise MeasurementError("dt_s", dt_s, f"a control interval in (0, {self.settings.max_dt_s}] s")
        return tuple(values)

    def _observation(self, psi: float, bearing: Any, rng: Any, frame: str) -> tuple[float, float] | None:
        self._reject = 0
        self.last_rejection = None
        if bearing is None and rng is None:
            return None
        err = None
        if bearing is None or rng is None:
            self._reject = 1
            err = MeasurementError("target_range_m" if rng is None else "target_bearing_rad", None,
                                   "bearing and range together (or both None)")
        elif not _finite(bearing):
            self._reject = 2
            err = MeasurementError("target_bearing_rad", bearing, "a finite angle in rad")
        elif not _finite(rng):
            self._reject = 3
            err = MeasurementError("target_range_m", rng, "a finite range in m")
        elif not 0.0 <= float(rng) <= self.settings.max_range_m:
            self._reject = 4
            err = MeasurementError("target_range_m", rng, f"a range in [0, {self.settings.max_range_m}] m")
        if err is not None:
            self.last_rejection = err
            return None
        b = float(bearing)
        if frame == "body":
            b = psi + b
        elif frame == "body_cw":
            b = psi - b
        return wrap_angle(b), float(rng)

    def _step(self, t_s: float, nav: Any, bearing: Any, rng: Any, dt_s: Any, frame: str) -> ControlOutput:
        x, y, psi, u, v, r = self._nav(t_s, nav, dt_s)
        dt = float(dt_s)
        self._t_prev = t_s
        meas = self._observation(psi, bearing, rng, frame)
        has = meas is not None
        b, rg = meas if has else (0.0, 0.0)
        mission_step(self.cs, self.q, self.p, float(t_s), x, y, psi, u, v, r, has, b, rg, dt, self.out)
        o = self.out
        if not np.all(np.isfinite(o)):
            bad = {n: float(o[i]) for i, n in enumerate(LY.OUT_NAMES) if not math.isfinite(o[i])}
            raise FloatingPointError(f"PredictiveSalvageController produced a non-finite output: {bad}")
        reject = self._reject or int(o[LY.OUT_REJECT])
        if int(o[LY.OUT_REJECT]) == 5:
            self.last_rejection = MeasurementError("target", meas, "within the estimator's gate")
        diag = {name: float(o[i]) for i, name in enumerate(LY.OUT_NAMES[5:], start=5)}
        diag["reject_code"] = float(reject)
        diag["obs_rejected"] = 1.0 if reject else 0.0
        out = ControlOutput(PropellerCommand(float(o[LY.OUT_NL]), float(o[LY.OUT_NR]), bool(o[LY.OUT_SAT])),
                            float(o[LY.OUT_PSI_D]), float(o[LY.OUT_U_D]),
                            PHASE_NAMES[int(o[LY.OUT_PHASE])], diag)
        self.last_output = out
        return out


