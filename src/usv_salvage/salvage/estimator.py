"""Target position and velocity from successive bearing/range observations.

The boat observes only the target's global bearing psi_t and range l_t (section 2.1); the
target's position is P_t = (x + l_t cos psi_t, y + l_t sin psi_t) and its velocity must be
estimated. Decision: a constant-velocity Kalman filter on the global position (state x, y, vx, vy):
- it takes any sampling interval and missing observations natively (predict only), which a
  fixed-gain alpha-beta filter does not;
- the measurement covariance is the bearing/range noise mapped into x/y
  (J diag(sigma_l^2, sigma_b^2) J^T with J the Jacobian of the polar-to-Cartesian map), so a far
  target (large cross-range error) is trusted less, as it should be;
- white-acceleration process noise (`accel_std_mps2`, 0.02 m/s^2: a drifting target) makes the
  velocity estimate a low-pass of the position differences with a time constant of a few seconds;
- a chi-square gate (`gate_sigma`) rejects outliers; `reinit_after_rejections` consecutive
  rejections restart the filter (the target is elsewhere).
Measured convergence (tests/test_stt.py): docs/decisions.md, "The target estimator".
"""

from __future__ import annotations

import math

import numpy as np

from usv_salvage.salvage.params import EstimatorParams


class TargetEstimator:
    """Constant-velocity Kalman filter of the target (global frame)."""

    def __init__(self, params: EstimatorParams | None = None) -> None:
        self.params = params if params is not None else EstimatorParams()
        self.x = np.zeros(4)
        self.P = np.zeros((4, 4))
        self.initialized = False
        self.rejections = 0
        self.last_innovation_sigma = 0.0

    def reset(self) -> None:
        self.x[:] = 0.0
        self.P[:] = 0.0
        self.initialized = False
        self.rejections = 0
        self.last_innovation_sigma = 0.0

    # --- measurement model -----------------------------------------------------------------

    def measurement(self, own_x_m: float, own_y_m: float, bearing_rad: float, range_m: float
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Target position and its covariance from one (global) bearing/range observation."""
        c = math.cos(bearing_rad)
        s = math.sin(bearing_rad)
        z = np.array([own_x_m + range_m * c, own_y_m + range_m * s])
        pr = self.params
        sl2 = pr.range_std_m**2
        sb2 = (range_m * pr.bearing_std_rad) ** 2
        # Covariance in (along-range, cross-range) axes rotated into x/y.
        R = np.array([[c * c * sl2 + s * s * sb2, c * s * (sl2 - sb2)],
                      [c * s * (sl2 - sb2), s * s * sl2 + c * c * sb2]])
        R += np.eye(2) * pr.position_std_floor_m**2
        return z, R

    # --- filter steps ----------------------------------------------------------------------

    def predict(self, dt_s: float) -> None:
        if not self.initialized or dt_s <= 0.0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt_s
        q = self.params.accel_std_mps2**2
        dt2, dt3, dt4 = dt_s * dt_s, dt_s**3, dt_s**4
        Q = np.zeros((4, 4))
        for i in (0, 1):
            Q[i, i] = 0.25 * dt4 * q
            Q[i, i + 2] = Q[i + 2, i] = 0.5 * dt3 * q
            Q[i + 2, i + 2] = dt2 * q
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q

    def update(self, own_x_m: float, own_y_m: float, bearing_rad: float, range_m: float) -> bool:
        """Fuse one observation; False if it was rejected by the gate."""
        z, R = self.measurement(own_x_m, own_y_m, bearing_rad, range_m)
        if not self.initialized:
            self._initialize(z, R)
            return True
        H = np.zeros((2, 4))
        H[0, 0] = H[1, 1] = 1.0
        innovation = z - H @ self.x
        S = H @ self.P @ H.T + R
        S_inv = np.linalg.inv(S)
        d2 = float(innovation @ S_inv @ innovation)
        self.last_innovation_sigma = math.sqrt(max(d2, 0.0))
        if self.last_innovation_sigma > self.params.gate_sigma:
            self.rejections += 1
            if self.rejections >= self.params.reinit_after_rejections:
                self._initialize(z, R)
                return True
            return False
        self.rejections = 0
        K = self.P @ H.T @ S_inv
        self.x = self.x + K @ innovation
        # Joseph form keeps P symmetric positive definite.
        I_KH = np.eye(4) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T
        return True

    def _initialize(self, z: np.ndarray, R: np.ndarray) -> None:
        self.x = np.array([z[0], z[1], 0.0, 0.0])
        v2 = self.params.initial_speed_std_mps**2
        self.P = np.zeros((4, 4))
        self.P[:2, :2] = R
        self.P[2, 2] = self.P[3, 3] = v2
        self.initialized = True
        self.rejections = 0

    # --- read-outs --------------------------------------------------------------------------

    @property
    def position_m(self) -> tuple[float, float]:
        return float(self.x[0]), float(self.x[1])

    @property
    def velocity_mps(self) -> tuple[float, float]:
        return float(self.x[2]), float(self.x[3])

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.x[2], self.x[3])

    @property
    def speed_std_mps(self) -> float:
        return math.sqrt(max(0.5 * (self.P[2, 2] + self.P[3, 3]), 0.0))
