"""`SalvageController`: the whole STT algorithm as one object a real boat can run.

Each control period it takes what the boat measures -- own position (RTK), heading, surge/sway
speed and yaw rate (IMU), the target's bearing and range from perception (or None when not
seen) -- and returns left/right propeller speed commands, its phase and diagnostics. It needs no
simulator; it is also the `ControlSystem` the simulator runs (`reset()`, `step(obs, dt_s)`).

    ctrl = SalvageController(PAPER_SIM, SalvageParams(workspace_radius_m=6.25))
    out = ctrl.update(t_s, nav, bearing_rad, range_m)      # nav: VesselState or alike
    send(out.propellers.n_left_rps, out.propellers.n_right_rps)

Contract (the rules are `salvage.inputs`', shared with the predictive controller; README "Inputs
and limits"; tested in tests/test_salvage_controller.py):
- Bearing frames (`SalvageParams.bearing_frame`, or `bearing_frame=` per call): "global" =
  counter-clockwise from east (the simulator's `Observation`); "body" = relative to the bow,
  counter-clockwise (positive to port); "body_cw" = relative to the bow, clockwise (positive to
  starboard, the usual camera/lidar convention in NED). Range is from the body origin.
- Unusable own navigation, time stamp or control interval raises `MeasurementError` (the only
  exception for bad data) and changes nothing; the caller commands `STOP` for that period.
- An unusable target observation (not a finite real number, range < 0 or > `max_range_m`, a
  bearing without a range), or one the estimator's gate rejects (code 5), is never raised: it is
  treated as missing and reported (`obs_rejected`, `reject_code`, `REJECT_CODES`,
  `last_rejection`).
- WAITING before the first observation and TARGET_LOST after `lost_timeout_s` without one (the
  estimate propagated until then; restarted from the next observation): zero commands. A target
  faster than the phase's speed cap is chased at the cap (`target_outrunning` = 1).
- Outputs are always finite (checked: a non-finite one would be a FloatingPointError); any
  other exception is a bug and resets the controller before it propagates.
- The construction compiles every kernel `update` can reach (`warm_up`).

Phases: RAPID_APPROACH = `rapid.RapidApproach` (Dubins path, PLOS at u_max) with the Table 1
PID as it is; BRAKING = both propellers at -n_max; TERMINAL_TRACKING / HOLDING =
`terminal.TerminalGuidance` through a shaped PID (speed reference slew and thrust feed-forward,
`speed`; heading reference rate limit, integral separation, integrators reset when a stage starts
from rest; see `_terminal`). Why and what was measured: docs/decisions.md, "The published STT".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from usv_salvage.angles import wrap_angle
from usv_salvage.boat import load_boat, preset_gains
from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import MeasurementError, ParameterError
from usv_salvage.model import actuate_propeller
from usv_salvage.params import ControllerGains, Vessel
from usv_salvage.salvage import keypoint as kp
from usv_salvage.salvage.estimator import TargetEstimator
from usv_salvage.salvage.inputs import (
    REJECT_CODES,
    CheckedController,
    ControlClock,
    InputLimits,
    ObservationCheck,
)
from usv_salvage.salvage.params import SalvageParams, check_against_vessel, max_thrust_accel_mps2
from usv_salvage.salvage.rapid import RapidApproach
from usv_salvage.salvage.speed import (
    SpeedSlew,
    speed_after_release_mps,
    stopping_distance_m,
    thrust_feedforward_rps,
)
from usv_salvage.salvage.stt import Phase, PhaseInputs, PhaseMachine, Transition
from usv_salvage.salvage.terminal import Stage, TerminalGuidance
from usv_salvage.sim.simulator import Observation
from usv_salvage.types import ControlOutput, PropellerCommand, VesselState

__all__ = ["REJECT_CODES", "SalvageController"]


class SalvageController(CheckedController):
    """The STT algorithm (rapid approach, braking, terminal tracking, holding) as one object;
    `update` / `step` (input checks, reset on an internal failure) from `inputs.CheckedController`."""

    STOP = PropellerCommand(0.0, 0.0, False)

    def __init__(self, vessel: Vessel, params: SalvageParams | None = None,
                 gains: ControllerGains | None = None, guidance_law: str = "plos",
                 guidance_overrides: Mapping[str, Any] | None = None, *, warm_up: bool = True
                 ) -> None:
        self.vessel = vessel
        self.params = params if params is not None else SalvageParams()
        # No silent Table 1: the gains of the vessel's boat preset, or an error asking for them.
        self.gains = gains = gains if gains is not None else preset_gains(vessel)
        pr = self.params
        check_against_vessel(pr, vessel)
        self.guidance_law = guidance_law
        self.guidance_overrides = dict(guidance_overrides or {})
        self.limits = InputLimits.for_controller(vessel, pr)
        self.clock = ControlClock.for_params(pr)
        self._default_frame = pr.bearing_frame
        self._p = vessel.as_array()
        self.controller = HeadingSpeedController(vessel, gains)
        self.estimator = TargetEstimator(pr.estimator)
        self.machine = PhaseMachine(pr.terminal_switch_m(vessel), pr.rapid_resume_m(vessel),
                                    pr.braking_exit_speed_mps, pr.capture_confirm_s,
                                    pr.release_confirm_s, pr.rapid_approach_enabled,
                                    pr.brake_clearance_m(vessel))
        self.terminal = TerminalGuidance(vessel, pr)
        self.rapid = (RapidApproach(vessel, gains, pr, self.controller, guidance_law,
                                    dict(guidance_overrides or {}))
                      if pr.rapid_approach_enabled else None)
        accel = pr.speed_slew_fraction * max_thrust_accel_mps2(vessel)
        self.slew = SpeedSlew(accel, accel)
        self.reset()
        # Seconds the construction spent compiling / loading kernels (0.0 once done in this
        # process); also logged at INFO on the "usv_salvage.salvage" logger.
        self.warm_up_s = self.warm_up() if warm_up else 0.0

    def warm_up(self) -> float:
        """Compile (or load from the cache) every kernel `update` can reach, by running throwaway
        copies of this controller through short synthetic missions; once per process and
        guidance law (later calls return at once). Leaves this controller untouched. Returns the
        seconds it took (0.0 if already done). Called by the construction unless warm_up=False."""
        from usv_salvage.salvage.warmup import warm_up_controller

        return warm_up_controller(self)

    @classmethod
    def from_boat(cls, boat: Any, **kw: Any) -> SalvageController:
        """The controller for a boat: a preset name, a directory written by `onboard`, a boat.toml
        or a `BoatConfig` (vessel, gains and [salvage] settings from it)."""
        cfg = load_boat(boat)
        values = {k: v for k, v in cfg.salvage.items() if k != "controller"}  # this class is the choice
        try:
            params = SalvageParams.from_mapping(values)
        except ParameterError as exc:
            raise ParameterError(f"salvage.{exc.field}", exc.value, exc.expected, cfg.source) from None
        return cls(cfg.vessel, params, gains=cfg.gains, **kw)

    # --- state ---------------------------------------------------------------------------------

    def reset(self) -> None:
        self.controller.reset()
        self.estimator.reset()
        self.machine.reset()
        self.terminal.reset()
        self.terminal.reset_sway()
        if self.rapid is not None:
            self.rapid.reset()
        self.slew.reset()
        self.clock.reset()
        self._time_since_seen_s = math.inf
        self._n_left = 0.0
        self._n_right = 0.0
        self._slew_valid = False
        self._psi_ref = 0.0
        self.last_rejection: MeasurementError | None = None
        self.last_output: ControlOutput | None = None

    @property
    def phase(self) -> Phase:
        return self.machine.phase

    @property
    def stage(self) -> Stage:
        return self.terminal.stage

    @property
    def transitions(self) -> list[Transition]:
        return list(self.machine.transitions)

    # --- the control period (the entry points `update` and `step`: inputs.CheckedController) --

    def _period(self, t_s: float, dt_s: float, nav: VesselState, obs: ObservationCheck
                ) -> ControlOutput:
        self._reject_code = obs.code
        self.last_rejection = obs.error
        meas = (obs.bearing_rad, obs.range_m) if obs.valid else None
        pr = self.params

        est = self.estimator
        est.predict(dt_s)
        seen = False
        if meas is not None and self._time_since_seen_s > pr.lost_timeout_s:
            # Re-acquired after the timeout: the propagated estimate is stale, start afresh.
            est.reset()
        if meas is not None:
            if est.update(nav.x_m, nav.y_m, meas[0], meas[1]):
                seen = True
            else:
                self._reject_code = 5
                self.last_rejection = MeasurementError(
                    "target", meas, f"within {pr.estimator.gate_sigma} sigma of the estimate "
                    f"(was {est.last_innovation_sigma:.1f} sigma)")
        self._time_since_seen_s = 0.0 if seen else self._time_since_seen_s + dt_s
        has_estimate = est.initialized and self._time_since_seen_s <= pr.lost_timeout_s + 1e-9

        target_xy = est.position_m
        target_v = est.velocity_mps
        water_v = target_v if pr.water_velocity_model == "target_drift" else (0.0, 0.0)
        ch, sh = math.cos(nav.psi_rad), math.sin(nav.psi_rad)
        water_speed = nav.u_mps - (water_v[0] * ch + water_v[1] * sh)
        # BRAKING ends on the speed the boat would keep once the reversed propellers spin back.
        brake_speed = water_speed
        if self.machine.phase is Phase.BRAKING:
            brake_speed = min(water_speed, speed_after_release_mps(
                water_speed, self._n_left, self._n_right, self._p, 0.05))
        if has_estimate:
            self.terminal.track_sway(nav, water_v, dt_s)
        distance = math.hypot(target_xy[0] - nav.x_m, target_xy[1] - nav.y_m)
        captured = bool(has_estimate and kp.in_starboard_workspace(
            nav.x_m, nav.y_m, nav.psi_rad, target_xy[0], target_xy[1], pr.workspace_radius_m))

        # Stopping distance relative to the target (it matters only in the rapid approach).
        d_stop = 0.0
        if self.machine.phase is Phase.RAPID_APPROACH:
            u_rel = nav.u_mps - (target_v[0] * ch + target_v[1] * sh)
            d_stop = stopping_distance_m(u_rel, self._n_left, self._n_right, self._p, 0.05)
        before = self.machine.phase
        phase = self.machine.update(PhaseInputs(t_s, has_estimate, distance, brake_speed, captured, d_stop))
        if phase is not before:
            self._enter(phase, before, t_s, nav, target_xy, target_v, water_v)

        diag: dict[str, float] = {}
        cap = 0.0
        if phase in (Phase.WAITING, Phase.TARGET_LOST):
            cmd, psi_d, u_d = self.STOP, nav.psi_rad, 0.0
        elif phase is Phase.RAPID_APPROACH:
            obs = Observation(t_s, nav, *(meas if meas is not None else (None, None)))
            rc = self.rapid.step(obs, t_s, nav, target_xy, target_v, water_v,  # type: ignore[union-attr]
                                 self._n_left, self._n_right, dt_s)
            diag.update(_guidance_diagnostics(rc.diagnostics))
            if rc.output is None:
                # PIVOT: turn in place with the shaped PID of the slow phases.
                cmd, u_d, diag_track = self._track(nav, rc.psi_d_rad, rc.u_d_mps,
                                                   nav.u_mps - water_speed, dt_s)
                psi_d = rc.psi_d_rad
                diag.update(diag_track)
            else:
                cmd, psi_d, u_d = rc.output.propellers, rc.output.psi_d_rad, rc.output.u_d_mps
                self._slew_valid = False
            diag["stopping_distance_m"] = d_stop
            cap = pr.rapid_speed_mps
        elif phase is Phase.BRAKING:
            n_max = self.vessel.n_max_rps
            cmd, psi_d, u_d = PropellerCommand(-n_max, -n_max, True), nav.psi_rad, 0.0
            cap = pr.rapid_speed_mps
            self._slew_valid = False
        else:
            cmd, psi_d, u_d, diag_t = self._terminal(nav, target_xy, target_v, water_v, dt_s)
            diag.update(diag_t)
            cap = pr.terminal_speed_max_mps

        self._n_left = actuate_propeller(cmd.n_left_rps, self._n_left, self._p, dt_s)
        self._n_right = actuate_propeller(cmd.n_right_rps, self._n_right, self._p, dt_s)
        xb, yb = kp.body_offset(nav.x_m, nav.y_m, nav.psi_rad, target_xy[0], target_xy[1])
        diag.update({
            "phase_code": phase.code,
            "target_seen": 1.0 if seen else 0.0,
            "obs_rejected": 1.0 if self._reject_code else 0.0,
            "reject_code": float(self._reject_code),
            "time_since_seen_s": min(self._time_since_seen_s, 1e9),
            "target_x_est_m": target_xy[0],
            "target_y_est_m": target_xy[1],
            "target_vx_est_mps": target_v[0],
            "target_vy_est_mps": target_v[1],
            "target_speed_est_mps": est.speed_mps,
            "target_range_est_m": distance,
            "target_body_x_m": xb,
            "target_body_y_m": yb,
            "captured_est": 1.0 if captured else 0.0,
            "water_speed_mps": water_speed,
            "target_outrunning": 1.0 if (has_estimate and cap > 0.0 and est.speed_mps > cap) else 0.0,
        })
        return ControlOutput(cmd, float(psi_d), float(u_d), phase.value, diag)

    def _enter(self, phase: Phase, before: Phase, t_s: float, nav: VesselState,
               target_xy: tuple[float, float], target_v: tuple[float, float],
               water_v: tuple[float, float]) -> None:
        """Hooks of the phase transitions."""
        if phase is Phase.RAPID_APPROACH:
            self.controller.reset()
            self._slew_valid = False
            self.rapid.start(t_s, nav, target_xy, target_v, water_v,  # type: ignore[union-attr]
                             self._n_left, self._n_right)
        elif phase is Phase.TERMINAL_TRACKING and before is not Phase.HOLDING:
            # A fresh terminal manoeuvre: new stage machine, clean PID, slew from the actual speed.
            self.terminal.reset()
            self.controller.reset()
            self._slew_valid = False

    def _terminal(self, nav: VesselState, target_xy: tuple[float, float],
                  target_v: tuple[float, float], water_v: tuple[float, float], dt_s: float
                  ) -> tuple[PropellerCommand, float, float, dict[str, float]]:
        ch, sh = math.cos(nav.psi_rad), math.sin(nav.psi_rad)
        u_rel = nav.u_mps - (target_v[0] * ch + target_v[1] * sh)
        d_stop = stopping_distance_m(u_rel, self._n_left, self._n_right, self._p, 0.05)
        u_release = speed_after_release_mps(u_rel, self._n_left, self._n_right, self._p, 0.05)
        tc = self.terminal.update(nav, target_xy, target_v, water_v, dt_s, d_stop, u_release)
        diag_stop = {"stopping_distance_m": d_stop, "release_speed_mps": u_release}
        diag = dict(tc.diagnostics)
        diag.update(diag_stop)
        if tc.brake:
            n_max = self.vessel.n_max_rps
            self._slew_valid = False
            diag["heading_error_rad"] = wrap_angle(tc.psi_d_rad - nav.psi_rad)
            return PropellerCommand(-n_max, -n_max, True), tc.psi_d_rad, 0.0, diag
        if tc.reset_controller:
            self.controller.reset()
        cmd, u_ref, diag_track = self._track(nav, tc.psi_d_rad, tc.u_d_mps, tc.water_speed_mps, dt_s)
        diag.update(diag_track)
        return cmd, tc.psi_d_rad, u_ref, diag

    def _track(self, nav: VesselState, psi_d: float, u_d: float, water_h: float, dt_s: float
               ) -> tuple[PropellerCommand, float, dict[str, float]]:
        """The shaped PID of the slow phases (terminal tracking, the rapid approach's pivot):
        (psi_d, u_d over ground, water speed along the heading) -> propellers, u_ref, diagnostics."""
        pr = self.params
        # The slew acts on the speed through the water: over ground the desired speed also
        # changes with the current's projection on the heading, which the boat does not have to
        # "accelerate" for (turning in a 0.4 m/s current otherwise leaves u_ref lagging).
        if not self._slew_valid:
            self.slew.reset(nav.u_mps - water_h)
            self._psi_ref = nav.psi_rad
            self._slew_valid = True
        u_ref = water_h + self.slew.step(u_d - water_h, dt_s)
        # Heading reference rate limit: a large heading step saturates the differential thrust
        # and, with Table 1's weak derivative gain, overshoots into a spin (measured: 0.85 rad/s
        # when terminal tracking started right after the full-reverse brake).
        step = pr.heading_rate_max_radps * dt_s
        turn = min(max(wrap_angle(psi_d - self._psi_ref), -step), step)
        self._psi_ref = wrap_angle(self._psi_ref + turn)
        psi_ref = self._psi_ref
        # Integral separation: the heading integral only accumulates near convergence (Table 1's
        # k_hi is a steady-state trim; a 1.4 rad turn in place otherwise winds it up to 0.35 r/s,
        # holding the heading 0.05-0.07 rad off for ~50 s at speed -- measured).
        if abs(wrap_angle(psi_ref - nav.psi_rad)) > pr.heading_integral_band_rad:
            self.controller.reset_heading_integral()
        pid = self.controller.step(u_ref, psi_ref, nav.u_mps, nav.psi_rad, dt_s)
        n_ff = 0.0
        if pr.speed_feedforward:
            # The deceleration part of the feed-forward only while the boat is actually faster than
            # the reference: right after the brake the boat already slows faster than the slewed
            # reference, and a reverse-thrust feed-forward there drove it backwards through the
            # water, where the printed model is yaw-unstable (measured: a 1.7 rad/s spin).
            # No feed-forward at all while the boat is meant to stay put (ALIGN, HOLD): it raises
            # the mean propeller speed, and the differential thrust of the heading channel grows
            # with it (F ~ n|n|), so turning in place becomes violent (measured with it: a
            # 2.9 rad/s spin after the brake of the mission).
            accel = self.slew.rate_mps2
            if accel < 0.0 and nav.u_mps <= u_ref:
                accel = 0.0
            if u_d - water_h > pr.feedforward_min_speed_mps:
                n_ff = thrust_feedforward_rps(u_ref - water_h, accel, self._p)
        n_max = self.vessel.n_max_rps
        n_l = min(max(pid.n_left_rps + n_ff, -n_max), n_max)
        n_r = min(max(pid.n_right_rps + n_ff, -n_max), n_max)
        sat = pid.saturated or abs(pid.n_left_rps + n_ff) > n_max or abs(pid.n_right_rps + n_ff) > n_max
        diag = {"heading_error_rad": self.controller.last_heading_error_rad,
                "speed_error_mps": self.controller.last_speed_error_mps,
                "u_ref_mps": u_ref, "psi_ref_rad": psi_ref, "n_feedforward_rps": n_ff}
        return PropellerCommand(n_l, n_r, sat), u_ref, diag


def _guidance_diagnostics(diag: Mapping[str, float]) -> dict[str, float]:
    """The path follower's diagnostics, passed through. PLOS reports a prediction that left the
    finite numbers as an infinite `predicted_cost` (by design: it then keeps a bounded drift
    angle, the command stays finite); such values are left out and counted in
    `guidance_nonfinite` (present only then), so that every value `update` returns is finite."""
    out = {k: v for k, v in diag.items() if math.isfinite(v)}
    if len(out) != len(diag):
        out["guidance_nonfinite"] = float(len(diag) - len(out))
    return out
