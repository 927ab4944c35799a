"""Slots of the packed arrays the predictive mission controller's kernels take.

- `q` (float64[N_Q]): the controller's settings, every size- or speed-dependent one already
  derived from the boat (`settings.derive`), packed once at construction;
- `cs` (float64[N_CS]): the controller's whole state (target filter, water observer, propeller
  reproduction, phase and its timers, the chosen policy and the planner's bookkeeping); a fresh
  controller is `initial_state()`;
- `out` (float64[N_OUT]): what one control period returns (commands and diagnostics).

Names carry units. The Python wrapper (`controller.PredictiveSalvageController`) and the
compiled mission loop (`usv_salvage.batch.mission`) read and write these arrays only through
these names.
"""

from __future__ import annotations

import numpy as np

# --- q: settings (derived from the boat) ------------------------------------------------------
Q_NAMES = (
    "length_m", "beam_m", "target_radius_m", "workspace_radius_m",
    "hold_abeam_m", "band_lo_m", "band_hi_m", "clearance_required_m", "clearance_comfort_m",
    "transit_speed_mps", "approach_speed_mps", "reverse_speed_mps", "escape_speed_mps",
    "decel_mps2", "accel_mps2", "tau_position_s",
    "yaw_rate_cap_radps", "yaw_accel_radps2", "tau_yaw_rate_s", "tau_heading_s", "tau_speed_s",
    "lookahead_min_m", "lookahead_time_s", "heading_speed_scale_rad",
    "terminal_distance_m", "resume_distance_m",
    "horizon_s", "horizon_steps", "stiffness0_1ps", "stiffness1_1pm", "replan_period_s",
    "cand_heading_step_rad", "cand_along_step_m",
    "w_outside", "w_position", "w_velocity", "w_clearance", "w_infeasible", "tail_s",
    "est_bearing_std_rad", "est_range_std_m", "est_floor_m", "est_accel_std_mps2",
    "est_speed0_std_mps", "est_gate_sigma", "est_reinit",
    "obs_water_tau_s", "lost_timeout_s", "capture_confirm_s", "release_confirm_s",
    "scan_rate_radps", "sensor_limited", "sensor_fov_rad", "sensor_fov_centre_rad",
    "sensor_max_range_m", "uncertainty_sigmas",
    "effect_left_u", "effect_left_r", "effect_right_u", "effect_right_r", "astern_ratio_left",
    "astern_ratio_right", "inv00", "inv01", "inv10", "inv11",
    "leeway_min_mps", "speed_blend_mps", "go_heading_error_rad", "w_fov", "actuator_delay_s",
    "yaw_accel_max_radps2", "accel_max_mps2", "tilt_speed_mps",
    "leeway_prior_mps", "tau_sway_s", "thrust_applied", "astern_stable_mps",
)
(
    Q_L, Q_B, Q_RT, Q_RW,
    Q_DSTAR, Q_BAND_LO, Q_BAND_HI, Q_C_REQ, Q_C_COMF,
    Q_U_TRANSIT, Q_U_APP, Q_U_REV, Q_U_ESC,
    Q_A_DEC, Q_A_ACC, Q_TAU_POS,
    Q_R_CAP, Q_ALPHA_R, Q_TAU_R, Q_TAU_PSI, Q_TAU_U,
    Q_LA_MIN, Q_LA_TIME, Q_SPEED_SCALE,
    Q_D_TERM, Q_D_RESUME,
    Q_HORIZON, Q_NSTEPS, Q_STIFF0, Q_STIFF1, Q_REPLAN,
    Q_DPSI, Q_DA,
    Q_W_OUT, Q_W_POS, Q_W_VEL, Q_W_CLEAR, Q_W_INF, Q_TAIL,
    Q_EST_BSTD, Q_EST_RSTD, Q_EST_FLOOR, Q_EST_ACC,
    Q_EST_V0, Q_EST_GATE, Q_EST_REINIT,
    Q_OBS_TAU_W, Q_LOST, Q_CAPT_CONFIRM, Q_REL_CONFIRM,
    Q_SCAN_RATE, Q_SENSOR_LIMITED, Q_FOV, Q_FOV_CENTRE,
    Q_MAX_RANGE, Q_UNC_SIGMAS,
    Q_EL_U, Q_EL_R, Q_ER_U, Q_ER_R, Q_AST_L,
    Q_AST_R, Q_INV00, Q_INV01, Q_INV10, Q_INV11,
    Q_LEEWAY_MIN, Q_SPEED_BLEND, Q_GO_HEADING, Q_W_FOV, Q_DELAY,
    Q_ALPHA_MAX, Q_A_MAX, Q_TILT_SPEED,
    Q_LEEWAY_PRIOR, Q_TAU_V, Q_THRUST_APPLIED, Q_U_STABLE,
) = range(len(Q_NAMES))
N_Q = len(Q_NAMES)

# --- cs: controller state ---------------------------------------------------------------------
CS_NAMES = (
    "t_prev_s", "has_t",
    "kf_x", "kf_y", "kf_vx", "kf_vy",
    *(f"kf_p{i}{j}" for i in range(4) for j in range(4)),
    "kf_init", "kf_rejections", "kf_innovation_sigma", "since_seen_s",
    "obs_init", "obs_ur", "obs_vr", "obs_wx", "obs_wy", "obs_psi_prev", "obs_r_prev",
    "n_left_rps", "n_right_rps",
    "phase", "captured_since_s", "released_since_s",
    "th_kind", "th_psi", "th_d", "th_a", "th_u",
    "last_replan_s", "replans", "rollouts", "plan_cost", "plan_cmin_m", "plan_feasible",
    "mode", "hold_psi", "r_ref",
    "kf_rej_x", "kf_rej_y", "kf_rej_r00", "kf_rej_r01", "kf_rej_r11", "kf_rej_age_s",
)
(
    CS_T_PREV, CS_HAS_T,
    CS_KX, CS_KY, CS_KVX, CS_KVY,
) = range(6)
CS_P0 = 6
(
    CS_KF_INIT, CS_KF_REJ, CS_KF_SIG, CS_SINCE_SEEN,
    CS_OBS_INIT, CS_OBS_UR, CS_OBS_VR, CS_OBS_WX, CS_OBS_WY, CS_OBS_PSI, CS_OBS_R,
    CS_NL, CS_NR,
    CS_PHASE, CS_CAPT_SINCE, CS_REL_SINCE,
    CS_TH_KIND, CS_TH_PSI, CS_TH_D, CS_TH_A, CS_TH_U,
    CS_LAST_REPLAN, CS_REPLANS, CS_ROLLOUTS, CS_PLAN_COST, CS_PLAN_CMIN, CS_PLAN_FEAS,
    CS_MODE, CS_HOLD_PSI, CS_R_REF,
    CS_KF_ZX, CS_KF_ZY, CS_KF_ZR00, CS_KF_ZR01, CS_KF_ZR11, CS_KF_ZAGE,
) = range(CS_P0 + 16, len(CS_NAMES))
N_CS = len(CS_NAMES)

# --- out: one period's output -----------------------------------------------------------------
OUT_NAMES = (
    "n_left_cmd_rps", "n_right_cmd_rps", "saturated", "psi_d_rad", "u_d_mps", "phase_code",
    "target_seen", "reject_code", "time_since_seen_s",
    "target_x_est_m", "target_y_est_m", "target_vx_est_mps", "target_vy_est_mps",
    "target_range_est_m", "target_body_x_m", "target_body_y_m", "captured_est",
    "water_x_est_mps", "water_y_est_mps", "cross_track_m", "along_error_m", "mode_code",
    "plan_min_clearance_m", "plan_cost", "replans", "rollouts", "hull_clearance_est_m",
    "target_position_std_m", "goal_heading_rad", "goal_along_m",
)
(
    OUT_NL, OUT_NR, OUT_SAT, OUT_PSI_D, OUT_U_D, OUT_PHASE,
    OUT_SEEN, OUT_REJECT, OUT_SINCE_SEEN,
    OUT_TX, OUT_TY, OUT_TVX, OUT_TVY,
    OUT_RANGE, OUT_XB, OUT_YB, OUT_CAPTURED,
    OUT_WX, OUT_WY, OUT_CROSS, OUT_ALONG, OUT_MODE,
    OUT_PLAN_CMIN, OUT_PLAN_COST, OUT_REPLANS, OUT_ROLLOUTS, OUT_CLEAR_EST,
    OUT_POS_STD, OUT_GOAL_PSI, OUT_GOAL_A,
) = range(len(OUT_NAMES))
N_OUT = len(OUT_NAMES)

# Phase codes: the order of `salvage.stt.Phase` (the same names in outputs and summaries).
PH_WAITING, PH_RAPID, PH_BRAKING, PH_TERMINAL, PH_HOLDING, PH_LOST = range(6)

# Policy kinds (th_kind) and controller modes (diagnostic `mode_code`).
KIND_GOAL, KIND_HOLD = 0.0, 1.0
MODE_STOP, MODE_SCAN, MODE_TRANSIT, MODE_PLANNED, MODE_ESCAPE = range(5)
MODE_NAMES = ("stop", "scan", "transit", "planned", "escape")


def initial_state() -> np.ndarray:
    """The state of a freshly reset controller."""
    cs = np.zeros(N_CS)
    cs[CS_PHASE] = PH_WAITING
    cs[CS_CAPT_SINCE] = -1.0
    cs[CS_REL_SINCE] = -1.0
    cs[CS_LAST_REPLAN] = -1e18
    cs[CS_SINCE_SEEN] = 1e18
    cs[CS_PLAN_CMIN] = 1e9
    return cs
