"""Terminal tracking: key-point guidance for a stationary and for a moving target (section 3.2).

`TerminalGuidance.update` turns the target estimate into a desired heading and a desired speed
over ground (or a full-reverse brake request); the controller around it runs the PID.

Frames: the guidance works relative to the target, on speeds through the water u_w = u - w . h
(w = water velocity estimate, h = unit heading vector), and picks the stationary or the moving
logic on the target's velocity relative to the water, v_rel = v_t - w. `water_velocity_model`
"target_drift" (default): w = the target's estimated velocity, so a floating target drifting
with the current is tracked with the stationary logic; "none": w = 0 (the paper's simulation).

Stationary logic (eq. 18, Fig. 7), stages ALIGN -> APPROACH -> BRAKE -> HOLD:
- ALIGN: settle (zero speed through the water), then turn to the eq. 18 heading until it is
  within threshold_psi and stable (`heading_stable_time_s`, `yaw_rate_stable_radps`);
- APPROACH at `approach_speed_mps` relative to the target, PID integrators reset on entry;
- BRAKE: full reverse, from the paper's l_t - R_s <= 0.1 b rule, the predicted stopping distance
  or a positive range rate inside the workspace, until the speed after release is zero;
- HOLD (an addition): creep along the brake heading towards the target's body-forward offset,
  the heading weathervaned towards the target's leeway (`weathervane_*`), with REPOSITION, a
  sideways step when the target drifts out of the abeam band (`hold_reposition`).
Keep-out (an addition, every stage): a target whose track relative to the hull over
`keepout_horizon_s` comes within `keepout_margin_m` of the L x b rectangle overrides the speed
with whichever of {+evade, 0, -reverse_max} keeps the largest clearance.
Moving logic (eqs. 19-20): heading to `keypoint.moving_aim_point`, speed
    u_d = k_barrier(psi~) (v_t . h_d + sat(k_pt d~ + k_it int d~, +-closing_max))
with conditional integration (anti-windup).

Why each of these, what was tried and the measurements: docs/decisions.md, "The published STT".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from usv_salvage.angles import wrap_angle
from usv_salvage.model import vessel_derivative
from usv_salvage.params import VesselParams
from usv_salvage.salvage import keypoint as kp
from usv_salvage.salvage.params import SalvageParams
from usv_salvage.types import VesselState

REPOSITION_MIN_SPEED_MPS = 0.02


class Stage(Enum):
    ALIGN = "align"
    APPROACH = "approach"
    BRAKE = "brake"
    HOLD = "hold"
    MOVING = "moving"
    REPOSITION = "reposition"   # an addition: a sideways step in HOLD (see the module docstring)

    @property
    def code(self) -> float:
        return float(list(Stage).index(self))


@dataclass(frozen=True)
class TerminalCommand:
    psi_d_rad: float
    u_d_mps: float                # desired speed over ground (the PID's reference)
    water_speed_mps: float        # w . h along the actual heading (for the thrust feed-forward)
    brake: bool                   # full reverse requested (stationary stage BRAKE)
    reset_controller: bool        # the stage changed in a way that invalidates the PID integrals
    stage: Stage
    diagnostics: dict[str, float] = field(default_factory=dict)


class TerminalGuidance:
    """Key-point guidance with its own stage state; `reset()` forgets it."""

    def __init__(self, vessel: VesselParams, params: SalvageParams) -> None:
        self.vessel = vessel
        self.params = params
        self._p = vessel.as_array()
        self.reset_sway()
        self.reset()

    def reset(self) -> None:
        self.moving = False
        self.stage = Stage.ALIGN
        self._stable_s = 0.0
        self._outside_s = 0.0
        self._settle_s = 0.0
        self._settled = False
        self._settle_heading: float | None = None
        self._psi_hold: float | None = None
        self.integral_ms = 0.0
        self._evade_heading: float | None = None
        self._drift_lat_mps = 0.0
        self.hold_turn_rate_radps = 0.0
        self._band_out_s = 0.0
        self._repo_goal_m = 0.0
        self._repo_sign = 1.0
        self._repo_dir = 1.0
        self._repo_s = 0.0

    def _set_stage(self, stage: Stage) -> bool:
        changed = stage is not self.stage
        self.stage = stage
        self._stable_s = 0.0
        self._outside_s = 0.0
        self._settle_s = 0.0
        self._settled = False
        self._settle_heading = None
        self._drift_lat_mps = 0.0
        self.hold_turn_rate_radps = 0.0
        self._band_out_s = 0.0
        return changed

    def reset_sway(self) -> None:
        """Forget the sway estimate (a new mission); `reset()` keeps it (it is the boat's state)."""
        self.sway_through_water_mps = 0.0
        self._sway_valid = False

    def track_sway(self, nav: VesselState, water_v_mps: tuple[float, float], dt_s: float) -> None:
        """Follow the boat's sway through the water, every control period of every phase.

        In the frame of a constant current the vessel model is the model without current, in
        relative velocities (u_r = u - w . h, s = sway through the water), and its sway row does
        not depend on w: so `model.vessel_derivative` with zero current, fed (u_r, s, r), gives
        ds/dt (w = the water velocity the controller assumes: the target's under
        `target_drift`). It starts from the sway relative to that water frame (exact when the
        target does not drift through the water; the error dies out with m_v / Y_v = 29 s on
        paper-sim)."""
        ch, sh = math.cos(nav.psi_rad), math.sin(nav.psi_rad)
        wx, wy = water_v_mps
        if not self._sway_valid:
            self.sway_through_water_mps = nav.v_mps - (-wx * sh + wy * ch)
            self._sway_valid = True
            return
        u_r = nav.u_mps - (wx * ch + wy * sh)
        s_dot = vessel_derivative(nav.psi_rad, u_r, self.sway_through_water_mps, nav.r_radps,
                                  0.0, 0.0, self._p, 0.0, 0.0)[4]
        self.sway_through_water_mps += float(s_dot) * dt_s

    def _weathervane(self, nav: VesselState, vtx: float, vty: float, dt_s: float) -> float:
        """Turn the hold heading towards the target's drift relative to the water (see the module
        docstring); returns the turn rate (rad/s) applied to the hold heading."""
        pr = self.params
        psi = nav.psi_rad
        # The target's lateral (body y, to port) velocity relative to the boat, plus the boat's own
        # sway through the water: what is left is the target's lateral drift through the water.
        lateral = -vtx * math.sin(psi) + vty * math.cos(psi) - nav.v_mps + self.sway_through_water_mps
        a = dt_s / (pr.weathervane_filter_s + dt_s)
        self._drift_lat_mps += a * (lateral - self._drift_lat_mps)
        cap = pr.weathervane_rate_max_radps
        excess = math.copysign(max(abs(self._drift_lat_mps) - pr.weathervane_deadband_mps, 0.0),
                               self._drift_lat_mps)
        rate = min(max(pr.weathervane_gain_radpm * excess, -cap), cap)
        if self._psi_hold is None:
            self._psi_hold = psi
        self._psi_hold = wrap_angle(self._psi_hold + rate * dt_s)
        self.hold_turn_rate_radps = rate
        return rate

    def lateral_band_m(self) -> tuple[float, float]:
        """Abeam distances of the target (hold frame) HOLD accepts: from the hull side plus
        `hold_hull_clearance_m` to the workspace radius minus `hold_reach_margin_fraction` of the
        gap between hull side and workspace radius."""
        pr = self.params
        half_b = 0.5 * self.vessel.beam_m
        lo = half_b + pr.hold_hull_clearance_m
        hi = pr.workspace_radius_m - pr.hold_reach_margin_fraction * (pr.workspace_radius_m - half_b)
        return lo, max(hi, lo)

    def _reposition_transitions(self, nav: VesselState, xt: float, yt: float, dt_s: float) -> None:
        """HOLD -> REPOSITION when the target has been abeam outside the band for
        `reposition_confirm_s`; REPOSITION -> HOLD when the step is done or times out."""
        pr = self.params
        if not pr.hold_reposition or self._psi_hold is None:
            return
        xh, yh = kp.body_offset(nav.x_m, nav.y_m, self._psi_hold, xt, yt)
        lateral = -yh                      # > 0: to starboard of the hold heading
        if self.stage is Stage.HOLD:
            lo, hi = self.lateral_band_m()
            # Beyond the far edge only. A near-edge step (target too close) was tried: +5 captures
            # of 100 Monte Carlo missions, but turning in place by the tilt swings the hull
            # towards a target close abeam, and on the experiment boat (slow to turn, holding the
            # dummy 0.1 m off its side) it put the hull over the dummy in 2 of 3 noisy runs, even
            # with the start and abort checks on the clearance. Too close is the keep-out's job.
            outside = lateral > hi
            self._band_out_s = self._band_out_s + dt_s if outside else 0.0
            if self._band_out_s >= pr.reposition_confirm_s - 1e-9:
                goal = 0.5 * (lo + hi)
                psi_h = self._psi_hold
                self._set_stage(Stage.REPOSITION)
                self._psi_hold = psi_h
                self._repo_goal_m = goal
                self._repo_sign = 1.0 if lateral > goal else -1.0     # +1: move to starboard
                self._repo_dir = 1.0 if xh >= 0.0 else -1.0           # ahead: forwards
                self._repo_s = 0.0
            return
        self._repo_s += dt_s
        remaining = self._repo_sign * (lateral - self._repo_goal_m)
        if remaining <= pr.reposition_tolerance_m or self._repo_s >= pr.reposition_timeout_s - 1e-9:
            psi_h = self._psi_hold
            self._set_stage(Stage.HOLD)
            self._psi_hold = psi_h

    def _reposition_command(self, nav: VesselState, xt: float, yt: float) -> tuple[float, float]:
        """(psi_d, speed relative to the target) of the sideways step: tilt the heading by
        `reposition_tilt_rad` so that moving along it (forwards or backwards, whichever also
        brings the target back abeam) shifts the boat sideways; turn first, then move."""
        pr = self.params
        psi_h = self._psi_hold if self._psi_hold is not None else nav.psi_rad
        # Moving at s along psi_h + phi shifts the boat by s sin(phi) to port: to shift it to
        # starboard (sign +1) forwards, tilt clockwise.
        phi = -pr.reposition_tilt_rad * self._repo_sign * self._repo_dir
        psi_d = wrap_angle(psi_h + phi)
        # Turn first, to the same tolerance as the rapid approach's pivot.
        if abs(wrap_angle(psi_d - nav.psi_rad)) > pr.rapid_pivot_tolerance_rad:
            return psi_d, 0.0
        _, yh = kp.body_offset(nav.x_m, nav.y_m, psi_h, xt, yt)
        remaining = max(self._repo_sign * (-yh - self._repo_goal_m), 0.0)
        along = remaining / math.sin(pr.reposition_tilt_rad)
        cap = pr.hold_speed_max_mps if self._repo_dir > 0 else pr.reverse_speed_max_mps
        # The creep law of HOLD on the distance left along the tilted heading, plus a floor so
        # the last centimetres do not take minutes.
        return psi_d, self._repo_dir * min(pr.hold_gain_1ps * along + REPOSITION_MIN_SPEED_MPS, cap)

    def update(self, nav: VesselState, target_xy_m: tuple[float, float],
               target_v_mps: tuple[float, float], water_v_mps: tuple[float, float],
               dt_s: float, stopping_distance_m: float = 0.0,
               release_speed_mps: float = math.inf) -> TerminalCommand:
        """One period. `stopping_distance_m`: how far the USV would run under full reverse (the
        controller predicts it from the vessel model and the propeller state);
        `release_speed_mps`: the speed through the water the USV would still have if the brake
        were released now (the propellers need time to spin back)."""
        pr = self.params
        x, y, psi = nav.x_m, nav.y_m, nav.psi_rad
        xt, yt = target_xy_m
        vtx, vty = target_v_mps
        wx, wy = water_v_mps
        ch, sh = math.cos(psi), math.sin(psi)
        water_h = wx * ch + wy * sh
        # Relative velocity of the target w.r.t. the water decides the logic (with hysteresis).
        vrx, vry = vtx - wx, vty - wy
        v_rel = math.hypot(vrx, vry)
        reset_ctrl = False
        if not self.moving and v_rel > pr.moving_on_speed_mps:
            self.moving = True
            self._set_stage(Stage.MOVING)
            self.integral_ms = 0.0
            reset_ctrl = True
        elif self.moving and v_rel < pr.moving_off_speed_mps:
            self.moving = False
            self._set_stage(Stage.ALIGN)
            reset_ctrl = True
        dx, dy = xt - x, yt - y
        l_t = math.hypot(dx, dy)
        psi_t = math.atan2(dy, dx)
        r_s = pr.aux_radius_m
        if self.moving:
            cmd = self._moving(nav, xt, yt, vtx, vty, math.atan2(vry, vrx), water_h, l_t, dt_s)
        else:
            cmd = self._stationary(nav, xt, yt, vtx, vty, water_h, l_t, psi_t, dt_s, stopping_distance_m,
                                   release_speed_mps, (wx, wy))
        cmd = self._keep_out(nav, xt, yt, vtx, vty, water_h, cmd)
        diag = dict(cmd.diagnostics)
        diag.update({"distance_error_m": l_t - r_s, "target_rel_speed_mps": v_rel,
                     "stage_code": cmd.stage.code, "moving_logic": 1.0 if self.moving else 0.0})
        return TerminalCommand(cmd.psi_d_rad, cmd.u_d_mps, water_h, cmd.brake,
                               cmd.reset_controller or reset_ctrl, cmd.stage, diag)

    # --- keep-out (safety) --------------------------------------------------------------------

    def keepout_margin_m(self) -> float:
        """Clearance kept between the target and the hull: the parameter, but never more than a
        quarter of the gap between the hull side and the auxiliary circle (else a boat holding
        slightly inside the circle would be evading)."""
        gap = self.params.aux_radius_m - 0.5 * self.vessel.beam_m
        return max(min(self.params.keepout_margin_m, 0.25 * gap), 0.0)

    def _keep_out(self, nav: VesselState, xt: float, yt: float, vtx: float, vty: float,
                  water_h: float, cmd: TerminalCommand) -> TerminalCommand:
        """If the target's track relative to the hull (straight line over `keepout_horizon_s`)
        comes closer than the keep-out margin *and* is closing (the predicted clearance is at least
        `keepout_closing_m` below the present one), override the speed: of the speeds through the
        water {-reverse_max, 0, +evade} take the one with the largest predicted clearance, and hold
        the heading the evasion started with (turning would sweep the hull ends towards a close
        target). A target lying still close alongside (the experiment boat holds it 0.1-0.3 m
        from the hull side: 2.13 m workspace, 0.8 m half beam) does not trigger it."""
        pr = self.params
        margin = self.keepout_margin_m()
        if cmd.brake or margin <= 0.0:
            return cmd
        x, y, psi = nav.x_m, nav.y_m, nav.psi_rad
        ch, sh = math.cos(psi), math.sin(psi)
        xb, yb = kp.body_offset(x, y, psi, xt, yt)
        # Target velocity relative to the USV, in the body frame.
        vtb_x = vtx * ch + vty * sh
        vtb_y = -vtx * sh + vty * ch
        L, b = self.vessel.length_m, self.vessel.beam_m
        n = 20
        now = kp.predicted_clearance(xb, yb, vtb_x - nav.u_mps, vtb_y - nav.v_mps, L, b,
                                     pr.keepout_horizon_s, n)
        present = kp.hull_clearance(xb, yb, L, b)
        if now >= margin or present - now < pr.keepout_closing_m:
            self._evade_heading = None
            return cmd
        if self._evade_heading is None:
            self._evade_heading = psi
        best_u, best_c = 0.0, -1.0
        for u_w in (pr.evade_speed_mps, 0.0, -pr.reverse_speed_max_mps):
            u = water_h + u_w
            c = kp.predicted_clearance(xb, yb, vtb_x - u, vtb_y - nav.v_mps, L, b, pr.keepout_horizon_s, n)
            if c > best_c + 1e-9:
                best_u, best_c = u, c
        diag = dict(cmd.diagnostics)
        diag.update({"evading": 1.0, "predicted_clearance_m": now})
        return TerminalCommand(self._evade_heading, best_u, cmd.water_speed_mps, False, cmd.reset_controller,
                               cmd.stage, diag)

    # --- stationary target -------------------------------------------------------------------

    def _stationary(self, nav: VesselState, xt: float, yt: float, vtx: float, vty: float,
                    water_h: float, l_t: float, psi_t: float, dt_s: float,
                    stopping_distance_m: float, release_speed_mps: float,
                    water_v: tuple[float, float]) -> TerminalCommand:
        pr = self.params
        x, y, psi = nav.x_m, nav.y_m, nav.psi_rad
        ch, sh = math.cos(psi), math.sin(psi)
        target_h = vtx * ch + vty * sh          # target velocity along our heading
        u_rel = nav.u_mps - target_h            # our surge relative to the target
        r_s = pr.aux_radius_m
        margin = pr.brake_margin_m(self.vessel)
        psi_key = kp.stationary_heading(psi_t, l_t, r_s)
        reset_ctrl = False
        brake = False
        if self.stage is Stage.ALIGN and not self._settled:
            # Settle first: after braking the boat still slides through the water (sway is only
            # damped with m_v / Y_v = 29 s and a brake cannot touch it); turning in place now
            # swings that velocity onto the bow axis, backwards, where the printed model is
            # yaw-unstable (measured: 0.4 m/s residual sway after the mission's brake -> a
            # 2 rad/s spin). So hold the heading until the speed through the water is small.
            wx, wy = water_v
            vx = nav.u_mps * ch - nav.v_mps * sh - wx
            vy = nav.u_mps * sh + nav.v_mps * ch - wy
            if self._settle_heading is None:
                self._settle_heading = psi
            self._settle_s += dt_s
            # Through the water: the surge relative to the water frame and the sway estimate (a
            # target drifting through the water makes the frame's sway useless: measured, it held
            # every re-approach in a 0.1 m/s cross leeway for the whole 60 s timeout).
            speed_w = math.hypot(vx * ch + vy * sh, self.sway_through_water_mps) if self._sway_valid \
                else math.hypot(vx, vy)
            if speed_w <= pr.settle_speed_mps or self._settle_s >= pr.settle_timeout_s - 1e-9:
                self._settled = True
        if self.stage is Stage.ALIGN and self._settled:
            e = wrap_angle(psi_key - psi)
            if abs(e) < pr.heading_threshold_rad and abs(nav.r_radps) < pr.yaw_rate_stable_radps:
                self._stable_s += dt_s
            else:
                self._stable_s = 0.0
            if self._stable_s >= pr.heading_stable_time_s - 1e-9:
                reset_ctrl = self._set_stage(Stage.APPROACH)
        if self.stage is Stage.APPROACH:
            e = wrap_angle(psi_key - psi)
            # Range rate from the estimated target velocity and our own (smooth, unlike the
            # difference of two noisy ranges): > 0 once the closest point is passed.
            vx = nav.u_mps * ch - nav.v_mps * sh
            vy = nav.u_mps * sh + nav.v_mps * ch
            opening = l_t > 0.0 and ((vtx - vx) * (xt - x) + (vty - vy) * (yt - y)) / l_t > 0.0
            xk, yk = kp.tangent_point(x, y, xt, yt, r_s)
            to_key = (xk - x) * ch + (yk - y) * sh
            early = pr.brake_on_stopping_distance and to_key <= stopping_distance_m
            if l_t - r_s <= margin or early or (opening and l_t <= pr.workspace_radius_m):
                self._set_stage(Stage.BRAKE)
                self._psi_hold = psi
            elif abs(e) > 10.0 * pr.heading_threshold_rad:
                reset_ctrl = self._set_stage(Stage.ALIGN)
        if self.stage is Stage.BRAKE and min(u_rel, release_speed_mps) <= pr.brake_stop_speed_mps:
            reset_ctrl = self._set_stage(Stage.HOLD)
        if self.stage in (Stage.HOLD, Stage.REPOSITION):
            xb, yb = kp.body_offset(x, y, psi, xt, yt)
            inside = xb * xb + yb * yb <= pr.workspace_radius_m**2 and yb <= 0.0
            self._outside_s = 0.0 if inside else self._outside_s + dt_s
            if self._outside_s >= pr.reapproach_time_s - 1e-9:
                reset_ctrl = self._set_stage(Stage.ALIGN)
            else:
                self._reposition_transitions(nav, xt, yt, dt_s)
        # Commands of the (possibly new) stage.
        stage = self.stage
        if stage is Stage.ALIGN:
            settling = not self._settled and self._settle_heading is not None
            psi_d, u_rel_d = (self._settle_heading if settling else psi_key), 0.0
        elif stage is Stage.APPROACH:
            psi_d, u_rel_d = psi_key, pr.approach_speed_mps
        elif stage is Stage.BRAKE:
            psi_d, u_rel_d, brake = (self._psi_hold if self._psi_hold is not None else psi), 0.0, True
        elif stage is Stage.REPOSITION:
            psi_d, u_rel_d = self._reposition_command(nav, xt, yt)
        else:  # HOLD
            rate = self._weathervane(nav, vtx, vty, dt_s)
            psi_d = self._psi_hold if self._psi_hold is not None else psi
            xb, yb = kp.body_offset(x, y, psi, xt, yt)
            # Turning at `rate` about the boat's centre moves the target along the hull at yb x rate;
            # the creep cancels that (the boat circles the target, keeping it abeam).
            u_rel_d = min(max(pr.hold_gain_1ps * xb + yb * rate, -pr.reverse_speed_max_mps),
                          pr.hold_speed_max_mps)
        u_d = target_h + u_rel_d
        # Never command more reverse through the water than the cap.
        u_d = max(u_d, water_h - pr.reverse_speed_max_mps)
        xk, yk = kp.tangent_point(x, y, xt, yt, r_s)
        diag = {"key_x_m": xk, "key_y_m": yk, "k_barrier": 1.0, "stable_time_s": self._stable_s,
                "keypoint_heading_rad": psi_key, "hold_turn_rate_radps": self.hold_turn_rate_radps,
                "target_lateral_drift_mps": self._drift_lat_mps}
        return TerminalCommand(psi_d, u_d, water_h, brake, reset_ctrl, stage, diag)

    # --- moving target -----------------------------------------------------------------------

    def _moving(self, nav: VesselState, xt: float, yt: float, vtx: float, vty: float,
                course: float, water_h: float, l_t: float, dt_s: float) -> TerminalCommand:
        pr = self.params
        x, y, psi = nav.x_m, nav.y_m, nav.psi_rad
        r_s = pr.aux_radius_m
        xk, yk = kp.moving_keypoint(xt, yt, course, r_s)
        psi_d = kp.moving_heading(x, y, xk, yk, course, pr.aim_lookahead_m)
        e = wrap_angle(psi_d - psi)
        k_b = kp.speed_limit_factor(e, pr.speed_limit_scale_rad)
        if pr.moving_distance_error == "paper":
            d = kp.paper_distance_error(l_t, r_s)
        else:
            d = kp.projected_distance_error(x, y, xk, yk, psi_d)
        ff = 0.0
        if pr.target_feedforward:
            ff = max(0.0, vtx * math.cos(psi_d) + vty * math.sin(psi_d))
        corr = pr.k_pt_1ps * d + pr.k_it_1ps2 * self.integral_ms
        corr_c = min(max(corr, -pr.closing_speed_max_mps), pr.closing_speed_max_mps)
        u_raw = k_b * (ff + corr_c)
        lo = water_h - pr.reverse_speed_max_mps
        u_d = min(max(u_raw, lo), pr.terminal_speed_max_mps)
        if corr_c == corr and u_d == u_raw:
            self.integral_ms += d * dt_s
        diag = {"key_x_m": xk, "key_y_m": yk, "k_barrier": k_b, "moving_distance_error_m": d,
                "speed_integral_ms": self.integral_ms}
        return TerminalCommand(psi_d, u_d, water_h, False, False, Stage.MOVING, diag)
