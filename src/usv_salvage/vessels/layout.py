"""Slots of the packed vessel parameter vector `p` that every compiled kernel takes.

One vector serves every model kind (slot `P_KIND`), so the simulator, the batch loops, the PLOS
prediction, the STT's speed and stopping predictions, tuning and Monte Carlo run any vessel
through the same kernels. Slots 0-11 are those of the paper's printed model (section 2.2) and
keep their meaning in the general model (surge/sway/yaw mass incl. added mass, linear damping,
thrust deduction, ahead thrust coefficient, lever arm, propeller limits); the general model's
extra terms follow. Never hard-code the length: use `N_VESSEL_SLOTS`.
"""

from __future__ import annotations

(
    P_M_U,        # surge mass incl. added mass, m11 [kg]
    P_M_V,        # sway mass incl. added mass, m22 [kg]
    P_M_R,        # yaw inertia incl. added inertia, m33 [kg m^2]
    P_X_U,        # linear surge damping [kg/s]
    P_Y_V,        # linear sway damping [kg/s]
    P_N_R,        # linear yaw damping [kg m^2/s]
    P_T_P,        # thrust deduction t_p (surge thrust = (1 - t_p) (F_l + F_r))
    P_B_P,        # printed model's yaw-moment coefficient b_p (general model: 0)
    P_D0,         # lateral lever arm of each propeller from the centre line [m]
    P_THRUST,     # ahead thrust coefficient: F = k n|n| for n >= 0 [N/(r/s)^2]
    P_N_MAX,      # propeller speed limit [r/s]
    P_NDOT_MAX,   # propeller rate limit [r/s^2]
    P_KIND,       # model kind code (KIND_PRINTED, KIND_GENERAL)
    P_K_ASTERN,   # astern thrust coefficient: F = k n|n| for n < 0 [N/(r/s)^2]
    P_LAG_S,      # first-order propeller lag time constant [s] (0: none)
    P_M_VR,       # sway-yaw mass coupling m23 = m x_g - Y_rdot [kg m]
    P_X_UU,       # quadratic surge damping [kg/m]
    P_Y_VV,       # quadratic sway damping [kg/m]
    P_Y_R,        # linear sway force from yaw rate [kg m/s]
    P_N_V,        # linear yaw moment from sway [kg m/s]
    P_N_RR,       # quadratic yaw damping [kg m^2]
    P_TAU_X,      # constant body-frame disturbance force, surge [N]
    P_TAU_Y,      # ... sway [N]
    P_TAU_N,      # ... yaw moment [N m]
) = range(24)
N_VESSEL_SLOTS = 24

KIND_PRINTED = 0.0
KIND_GENERAL = 1.0
