"""Parameters of the salvage target tracking (STT) algorithm: validated, units in every name.

Paper values (Table 1, section 3) are the defaults where the paper gives one; every other default
is a decision documented beside its field, in the module docstrings of `salvage/` and, with its
measurements, in docs/decisions.md ("The published STT").
A bad value fails here, at construction, with the field's name and the offending value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from usv_salvage.errors import ParameterError
from usv_salvage.params import Vessel, _Validated, check_nonnegative, check_positive, check_range
from usv_salvage.validation import flag as _flag

WATER_VELOCITY_MODELS = ("target_drift", "none")
BEARING_FRAMES = ("global", "body", "body_cw")
DISTANCE_ERRORS = ("projected", "paper")
WORKSPACE_RADIUS_MAX_LENGTHS = 2.0


def _pos(default: float) -> Any:
    return field(default=default, metadata={"check": check_positive})


def _nonneg(default: float) -> Any:
    return field(default=default, metadata={"check": check_nonnegative})


def _frac(default: float) -> Any:
    return field(default=default, metadata={"check": lambda w, n, v: check_range(w, n, v, 0.0, 1.0)})


def _choice(default: str, options: tuple[str, ...]) -> Any:
    def check(where: str, name: str, value: Any) -> str:
        if not isinstance(value, str) or value not in options:
            raise ParameterError(name, value, f"one of {list(options)}", where)
        return value

    return field(default=default, metadata={"check": check})


@dataclass(frozen=True)
class EstimatorParams(_Validated):
    """Constant-velocity Kalman filter of the target's position and velocity (global frame).

    The measurement noise is what perception delivers (bearing and range standard deviations),
    with a floor so that a perfect simulated sensor does not make the filter overconfident; the
    process noise is a white acceleration (a drifting target barely accelerates). `gate_sigma`
    rejects an observation farther than that many standard deviations from the prediction;
    `reinit_after_rejections` consecutive rejections restart the filter on the new measurement
    (the target was re-detected somewhere else, or the estimate was wrong).
    """

    _where: ClassVar[str] = "salvage.estimator"

    bearing_std_rad: float = _nonneg(0.01)
    range_std_m: float = _nonneg(0.1)
    position_std_floor_m: float = _pos(0.05)
    accel_std_mps2: float = _pos(0.02)
    initial_speed_std_mps: float = _pos(1.0)
    gate_sigma: float = _pos(6.0)
    reinit_after_rejections: int = field(default=3)

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.reinit_after_rejections
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError("reinit_after_rejections", n, "a whole number >= 1", self._where)


@dataclass(frozen=True)
class SalvageParams(_Validated):
    """Everything the STT phase machine and the key-point guidance need besides the vessel.

    Geometry (section 3.2): the workspace of the arm is a semicircle of `workspace_radius_m` on
    the starboard side; the auxiliary circle has R_s = `aux_circle_ratio` x workspace radius
    (0.8, so Table 1's R_s = 5 m means a 6.25 m workspace).
    """

    _where: ClassVar[str] = "salvage"

    # --- geometry --------------------------------------------------------------------------
    workspace_radius_m: float = _pos(6.25)
    aux_circle_ratio: float = field(default=0.8,
                                    metadata={"check": lambda w, n, v: check_range(w, n, v, 0.05, 1.0)})
    # --- phase switching (section 3, Fig. 3/11) ---------------------------------------------
    rapid_approach_enabled: bool = _flag(True)
    # Terminal tracking below 10 L (paper); back to rapid approach only above 12 L (hysteresis).
    terminal_switch_lengths: float = _pos(10.0)
    rapid_resume_lengths: float = _pos(12.0)
    # Addition: brake before 10 L when the predicted stopping distance would leave less than this
    # (in boat lengths) to the target (see salvage/stt.py); 0 = the paper's 10 L rule alone.
    brake_clearance_lengths: float = _nonneg(2.0)
    rapid_speed_mps: float = _pos(5.0)           # u_max, Table 1
    # Dubins radius of the rapid-approach path. Measured on paper-sim: at 5 m/s the Table 1
    # controller holds a 0.02-0.025 rad/s turn (lag < 0.03 rad) and loses the turn at 0.05 rad/s,
    # so 200 m (0.025 rad/s at 5 m/s) is the smallest radius it follows.
    rapid_turning_radius_m: float = _pos(200.0)
    replan_distance_m: float = _pos(10.0)
    replan_interval_s: float = _pos(5.0)
    # Additions to the paper's rapid approach (see salvage/rapid.py, where the numbers are
    # measured): turn in place towards the path's start tangent before following it ...
    rapid_pivot: bool = _flag(True)
    rapid_pivot_tolerance_rad: float = _pos(0.1)
    rapid_pivot_yaw_rate_radps: float = _pos(0.05)
    rapid_pivot_timeout_s: float = _pos(90.0)
    # ... and again, stopping first, whenever a re-plan gives a path longer than this many times
    # the straight distance to its end (a Dubins loop: the target drifted abeam or behind) ...
    rapid_loop_ratio: float = _pos(1.5)
    # ... re-plan from the current pose when the path is this far off (3 x Delta = 13 m) ...
    replan_cross_track_m: float = _pos(39.0)
    # ... and bound the water velocity PLOS's prediction model is given (a wrong estimate must
    # not make the prediction diverge: measured, a 4.5 m/s one did).
    plos_water_speed_max_mps: float = _nonneg(1.0)
    # BRAKING (full reverse) ends when the speed through the water (or what is left of it once
    # the reversed propellers have spun back) is down to this: the terminal logic starts by
    # turning in place, which the printed model does badly while still under way (measured: a
    # hand-over at 1 m/s set the boat spinning at 0.9 rad/s in a 0.4 m/s current).
    braking_exit_speed_mps: float = _pos(0.2)
    # --- stationary target: three-stage speed plan (eq. 18, Fig. 7) ---------------------------
    heading_threshold_rad: float = _pos(0.05)    # threshold_psi, Table 1
    settle_speed_mps: float = _pos(0.1)
    settle_timeout_s: float = _nonneg(60.0)
    heading_stable_time_s: float = _nonneg(3.0)
    yaw_rate_stable_radps: float = _pos(0.02)
    approach_speed_mps: float = _pos(1.0)
    brake_margin_beam_fraction: float = _nonneg(0.1)   # brake when l_t - R_s <= 0.1 b
    brake_stop_speed_mps: float = _nonneg(0.0)
    brake_on_stopping_distance: bool = _flag(True)
    hold_gain_1ps: float = _nonneg(0.05)
    hold_speed_max_mps: float = _nonneg(0.3)
    # Reverse through the water is capped: the printed model is yaw-unstable below
    # u = -N_r / (m_v - m_u) = -0.197 m/s (paper-sim).
    reverse_speed_max_mps: float = _nonneg(0.1)
    reapproach_time_s: float = _pos(5.0)
    # Weathervaning in HOLD (an addition, see salvage/terminal.py): turn the hold heading at
    # gain x (the target's lateral drift through the water beyond the deadband), at most at the
    # rate cap, the drift low-passed over the filter time. Gain 0 = the fixed hold heading.
    # Deadband 0.01 m/s: see terminal.py (a sway-estimate error is not a drift).
    weathervane_gain_radpm: float = _nonneg(1.0)
    weathervane_deadband_mps: float = _nonneg(0.01)
    weathervane_rate_max_radps: float = _nonneg(0.02)
    weathervane_filter_s: float = _pos(5.0)
    # Sideways step in HOLD (an addition, stage REPOSITION, see salvage/terminal.py): when the
    # target has been abeam beyond R - fraction x (R - b/2) (R = workspace radius) for the
    # confirm time, tilt the hold heading by the tilt angle and move along it until the target is
    # within the tolerance of the middle of [b/2 + clearance, that far edge] (or the timeout).
    hold_reposition: bool = _flag(True)
    hold_hull_clearance_m: float = _nonneg(0.1)
    hold_reach_margin_fraction: float = _nonneg(0.15)
    reposition_confirm_s: float = _nonneg(2.0)
    reposition_tilt_rad: float = _pos(0.5)
    reposition_tolerance_m: float = _nonneg(0.2)
    reposition_timeout_s: float = _pos(60.0)
    # --- keep-out (safety; see salvage/terminal.py) ----------------------------------------
    # Horizon 20 s and evasion at 1 m/s (were 10 s and 0.5 m/s): a target closing sideways at
    # 0.15-0.2 m/s has to be seen early and cleared past a hull end fast (terminal.py, measured).
    keepout_margin_m: float = _nonneg(1.0)
    keepout_horizon_s: float = _pos(20.0)
    keepout_closing_m: float = _nonneg(0.2)
    evade_speed_mps: float = _pos(1.0)
    # --- moving target (eqs. 19-20) -------------------------------------------------------
    k_pt_1ps: float = _nonneg(0.1)
    k_it_1ps2: float = _nonneg(0.002)
    closing_speed_max_mps: float = _pos(1.0)
    terminal_speed_max_mps: float = _pos(3.0)
    aim_lookahead_m: float = _nonneg(6.0)
    speed_limit_scale_rad: float = _pos(1.0)      # k_barrier = 1 - tanh(|psi~| / scale)
    moving_distance_error: str = _choice("projected", DISTANCE_ERRORS)
    moving_on_speed_mps: float = _pos(0.15)
    moving_off_speed_mps: float = _pos(0.08)
    water_velocity_model: str = _choice("target_drift", WATER_VELOCITY_MODELS)
    target_feedforward: bool = _flag(True)
    # --- speed channel shaping -------------------------------------------------------------
    speed_feedforward: bool = _flag(True)
    feedforward_min_speed_mps: float = _nonneg(0.05)
    speed_slew_fraction: float = field(default=0.5,
                                       metadata={"check": lambda w, n, v: check_range(w, n, v, 0.01, 1.0)})
    heading_integral_band_rad: float = _pos(0.2)
    heading_rate_max_radps: float = _pos(0.2)
    # --- capture / holding -----------------------------------------------------------------
    capture_confirm_s: float = _nonneg(3.0)
    release_confirm_s: float = _nonneg(2.0)
    # --- measurements, loss of the target --------------------------------------------------
    lost_timeout_s: float = _nonneg(10.0)
    # The control interval accepted by `update` (see salvage/inputs.py): [min_dt_s, max_dt_s].
    # 1 ms: a loop faster than 1 kHz is not a boat's; a smaller step (5e-324 s from two nearly
    # equal time stamps) is a repeated stamp, and dividing by it gives infinities.
    min_dt_s: float = field(default=1e-3, metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-6, 1.0)})
    max_dt_s: float = field(default=1.0, metadata={"check": lambda w, n, v: check_range(w, n, v, 1e-6, 10.0)})
    max_range_m: float = _pos(10000.0)
    bearing_frame: str = _choice("global", BEARING_FRAMES)
    nominal_dt_s: float = _pos(0.1)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.estimator, dict):
            object.__setattr__(self, "estimator", EstimatorParams.from_mapping(self.estimator))
        if not isinstance(self.estimator, EstimatorParams):
            raise ParameterError("estimator", self.estimator, "an EstimatorParams", self._where)
        if self.rapid_resume_lengths <= self.terminal_switch_lengths:
            raise ParameterError("rapid_resume_lengths", self.rapid_resume_lengths,
                                 f"> terminal_switch_lengths = {self.terminal_switch_lengths} "
                                 "(the hysteresis band)", self._where)
        if self.moving_off_speed_mps >= self.moving_on_speed_mps:
            raise ParameterError("moving_off_speed_mps", self.moving_off_speed_mps,
                                 f"< moving_on_speed_mps = {self.moving_on_speed_mps} "
                                 "(the hysteresis band)", self._where)
        if self.nominal_dt_s > self.max_dt_s:
            raise ParameterError("nominal_dt_s", self.nominal_dt_s, f"<= max_dt_s = {self.max_dt_s}",
                                 self._where)
        if not self.min_dt_s <= self.nominal_dt_s:
            raise ParameterError("min_dt_s", self.min_dt_s, f"<= nominal_dt_s = {self.nominal_dt_s}",
                                 self._where)

    @property
    def aux_radius_m(self) -> float:
        """R_s, the radius of the auxiliary circle."""
        return self.aux_circle_ratio * self.workspace_radius_m

    def brake_margin_m(self, vessel: Vessel) -> float:
        """0.1 b of section 3.2.1: brake when l_t - R_s falls to this."""
        return self.brake_margin_beam_fraction * vessel.beam_m

    def terminal_switch_m(self, vessel: Vessel) -> float:
        return self.terminal_switch_lengths * vessel.length_m

    def rapid_resume_m(self, vessel: Vessel) -> float:
        return self.rapid_resume_lengths * vessel.length_m

    def brake_clearance_m(self, vessel: Vessel) -> float:
        return self.brake_clearance_lengths * vessel.length_m


def check_against_vessel(params: SalvageParams, vessel: Vessel) -> None:
    """The bounds of `SalvageParams` that depend on the hull (ParameterError naming the field):
    the auxiliary circle must reach past the hull side (R_s > b / 2: the key point would be inside
    the hull), and the workspace of an arm on the starboard side cannot reach farther than
    `WORKSPACE_RADIUS_MAX_LENGTHS` (2) hull lengths (a 1e9 m "workspace" makes any distance a
    capture)."""
    where = SalvageParams._where
    if params.aux_radius_m <= 0.5 * vessel.beam_m:
        raise ParameterError("workspace_radius_m", params.workspace_radius_m,
                             f"an auxiliary circle R_s = {params.aux_radius_m:.3f} m wider than half "
                             f"the beam ({0.5 * vessel.beam_m:.3f} m): the key point would be "
                             "inside the hull", where)
    limit = WORKSPACE_RADIUS_MAX_LENGTHS * vessel.length_m
    if params.workspace_radius_m > limit:
        raise ParameterError("workspace_radius_m", params.workspace_radius_m,
                             f"<= {limit:g} m ({WORKSPACE_RADIUS_MAX_LENGTHS:g} x the hull length "
                             f"{vessel.length_m:g} m: an arm on the starboard side)", where)


def max_thrust_accel_mps2(vessel: Vessel) -> float:
    """Acceleration of the vessel from both propellers at n_max, drag ignored."""
    return vessel.max_thrust_accel_mps2()


def check_salvage_params(value: Any) -> SalvageParams:
    if not isinstance(value, SalvageParams):
        raise ParameterError("params", value, "a SalvageParams", "salvage")
    return value


__all__ = [
    "BEARING_FRAMES",
    "DISTANCE_ERRORS",
    "WATER_VELOCITY_MODELS",
    "WORKSPACE_RADIUS_MAX_LENGTHS",
    "EstimatorParams",
    "SalvageParams",
    "check_against_vessel",
    "check_salvage_params",
    "max_thrust_accel_mps2",
]
