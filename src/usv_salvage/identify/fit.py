"""Grey-box identification of the general vessel model from a trial log.

    result = identify(read_trial_log("trial.csv"), length_m=2.0, beam_m=1.08, n_max_rps=20.0)
    result.vessel           # GeneralVesselParams
    result.validation       # held-out NRMSE of u, v, r
    result.parameters       # value, standard error, identified? per fitted parameter

Method (docs/decisions.md, "Identification and onboarding"):
1. Split: the first 70 % of the log is fitted, the last 30 % (`holdout_fraction`) held out.
2. Coverage: before any fit, the log is checked for the manoeuvres each parameter needs
   (`COVERAGE`); a missing one is an IdentificationError naming it and its parameters.
3. Start: an equation-error fit (linear least squares, `scipy.optimize.lsq_linear`) of the three
   rows of the model to Savitzky-Golay smoothed accelerations.
4. Refinement: multiple-shooting least squares (`scipy.optimize.least_squares`, trust-region
   reflective with a sparse finite-difference Jacobian): the fitted part is cut into segments of
   `segment_s`, each simulated by the package's own compiled model (`drive_open_loop`) from a
   free initial (u, v, r) driven by the logged propeller speeds; residuals are the simulated
   minus measured u, v, r divided by each channel's noise level (estimated from the log), plus
   continuity residuals between segments.
5. Standard errors from the Jacobian at the optimum, cov = s^2 (J^T J)^-1 over all unknowns
   (the segments' initial states included, so the model parameters' errors are marginal ones).
   A parameter is identified when its standard error is below `max_relative_se` of the larger of
   its value and its "significance floor" (the value at which it contributes 5 % of its row's
   force scale at the log's largest regressor). An unidentified parameter is an
   IdentificationError naming the manoeuvre that would determine it, never a number.
6. Validation: a free-run simulation over the held-out part from its first logged state driven
   by the logged propeller speeds; NRMSE = RMSE / (max - min) of the measured channel there.

Scale: with only applied propeller speeds, the dynamics fix the model up to a common scale of
masses, damping, thrust and disturbance. The scale is fixed by the surge mass (incl. added mass)
m_u = `surge_mass_kg`, by default estimated from the hull as 20 kg/m^3 x L^2 x B (80 kg for a
2 m x 1 m boat); motion is unaffected by this choice. The yaw row has a second, near-ambiguity:
the thrust deduction t_p and the lever arm d0 enter only as (1 - t_p) k (surge) and d0 k (yaw),
so t_p is fixed at 0 (absorbed into k) and d0 at `prop_half_spacing_m` (default 0.35 x beam);
the yaw inertia and damping are then in the units that d0 implies. The propeller lag and rate
limit are fitted from commanded and applied speeds when the log has command columns; otherwise
the rate limit is the largest rate the applied speeds show and the lag is 0 (not observable).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares, lsq_linear
from scipy.signal import savgol_filter
from scipy.sparse import lil_matrix

from usv_salvage.errors import IdentificationError, ParameterError
from usv_salvage.identify.kernels import actuate_sequence
from usv_salvage.identify.log import TrialLog
from usv_salvage.model import DEFAULT_PLANT_SUBSTEP_S, drive_open_loop
from usv_salvage.vessels import GeneralVesselParams
from usv_salvage.vessels import layout as L

# Fitted parameters (GeneralVesselParams field names) and the manoeuvre that determines each.
FIT_PARAMETERS: dict[str, str] = {
    "m_v_kg": "turning-circle",
    "m_r_kgm2": "turn-in-place",
    "m_vr_kgm": "zig-zag",
    "x_u_kgps": "acceleration",
    "x_uu_kgpm": "acceleration",
    "y_v_kgps": "turning-circle",
    "y_vv_kgpm": "turning-circle",
    "y_r_kgmps": "turning-circle",
    "n_v_kgmps": "turning-circle",
    "n_r_kgm2ps": "turn-in-place",
    "n_rr_kgm2": "turn-in-place",
    "k_ahead_ns2": "acceleration",
    "k_astern_ns2": "reverse",
    "disturbance_x_n": "rest",
    "disturbance_y_n": "rest",
    "disturbance_n_nm": "turn-in-place",
    "y_uv_kgpm": "turning-circle",
    # Going ahead N_uv |u| v is the Munk moment's (m_u - m_v) u v; only sway while moving astern
    # tells them apart (measured: without astern runs its standard error is 4x the floor).
    "n_uv_kg": "reverse",
    "n_ur_kgm": "zig-zag",
}
_SLOT = {"m_v_kg": L.P_M_V, "m_r_kgm2": L.P_M_R, "m_vr_kgm": L.P_M_VR, "x_u_kgps": L.P_X_U,
         "x_uu_kgpm": L.P_X_UU, "y_v_kgps": L.P_Y_V, "y_vv_kgpm": L.P_Y_VV, "y_r_kgmps": L.P_Y_R,
         "n_v_kgmps": L.P_N_V, "n_r_kgm2ps": L.P_N_R, "n_rr_kgm2": L.P_N_RR, "k_ahead_ns2": L.P_THRUST,
         "k_astern_ns2": L.P_K_ASTERN, "disturbance_x_n": L.P_TAU_X, "disturbance_y_n": L.P_TAU_Y,
         "disturbance_n_nm": L.P_TAU_N, "y_uv_kgpm": L.P_Y_UV, "n_uv_kg": L.P_N_UV, "n_ur_kgm": L.P_N_UR}
_NONNEG = {"x_u_kgps", "x_uu_kgpm", "y_v_kgps", "y_vv_kgpm", "n_r_kgm2ps", "n_rr_kgm2", "y_uv_kgpm",
           "n_ur_kgm"}
_POSITIVE = {"m_v_kg", "m_r_kgm2", "k_ahead_ns2", "k_astern_ns2"}
CHANNELS = ("u_mps", "v_mps", "r_radps")
MANOEUVRE_HELP = {
    "rest": "both propellers stopped for a few seconds (the boat drifts)",
    "acceleration": "both propellers ahead at two or more different steady levels",
    "reverse": "both propellers astern for a few seconds",
    "turn-in-place": "spins in place (propellers opposite) to port and to starboard",
    "turning-circle": "turns at speed (one propeller faster than the other) to port and starboard",
    "zig-zag": "alternating differential thrust at speed (the yaw rate changing sign)",
}
HULL_DENSITY_KGPM3 = 20.0       # surge-mass estimate m_u = 20 kg/m^3 x L^2 x B
LEVER_ARM_BEAM_FRACTION = 0.35  # default propeller lever arm d0 = 0.35 x beam


@dataclass(frozen=True)
class FittedParameter:
    name: str
    value: float
    std_error: float
    floor: float
    identified: bool
    manoeuvre: str

    @property
    def relative_se(self) -> float:
        return self.std_error / max(abs(self.value), self.floor)

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std_error": self.std_error, "relative_se": self.relative_se,
                "identified": self.identified, "manoeuvre": self.manoeuvre}


@dataclass(frozen=True)
class Validation:
    """Held-out free-run simulation: measured and simulated u, v, r and their NRMSE."""

    time_s: np.ndarray
    measured: np.ndarray      # (K, 3) u, v, r
    simulated: np.ndarray     # (K, 3)
    nrmse: dict[str, float]
    start_s: float

    @property
    def nrmse_max(self) -> float:
        return max(self.nrmse.values())


@dataclass(frozen=True)
class IdentificationResult:
    vessel: GeneralVesselParams
    parameters: dict[str, FittedParameter]
    validation: Validation
    fit_nrmse: dict[str, float]
    noise_std: dict[str, float]
    actuator: dict[str, Any]
    coverage: dict[str, float]
    scale: dict[str, Any]
    stats: dict[str, Any] = field(default_factory=dict)
    fit_trace: Validation | None = None

    def summary(self) -> dict[str, Any]:
        """The [identification] section of a boat.toml (JSON/TOML-able)."""
        return {
            "log": self.stats.get("source", ""),
            "method": "multiple-shooting least squares (scipy.optimize.least_squares), general model",
            "holdout_start_s": self.validation.start_s,
            "validation_nrmse": {**{k: float(v) for k, v in self.validation.nrmse.items()},
                                 "max": float(self.validation.nrmse_max)},
            "fit_nrmse": {k: float(v) for k, v in self.fit_nrmse.items()},
            "noise_std": {k: float(v) for k, v in self.noise_std.items()},
            "scale": dict(self.scale),
            "actuator": dict(self.actuator),
            "std_errors": {k: float(p.std_error) for k, p in self.parameters.items()},
            "relative_se": {k: float(p.relative_se) for k, p in self.parameters.items()},
            "condition_number": float(self.stats.get("condition_number", float("nan"))),
            "wall_s": float(self.stats.get("wall_s", 0.0)),
            "cpu_s": float(self.stats.get("cpu_s", 0.0)),
        }


# ---------------------------------------------------------------------------------------------
# Helpers


def noise_std(x: np.ndarray) -> float:
    """White-noise level of a sampled signal: the MAD of its second differences / sqrt(6)
    (a smooth signal's second differences are near zero at these rates)."""
    d2 = np.diff(np.asarray(x, dtype=float), 2)
    if d2.size < 3:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2)))) * 1.4826
    return mad / math.sqrt(6.0)


def _phis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """n|n| split by sign: (ahead part, astern part) of each propeller's thrust regressor."""
    q = n * np.abs(n)
    return np.where(n >= 0.0, q, 0.0), np.where(n < 0.0, q, 0.0)


def _substeps(dt: np.ndarray) -> np.ndarray:
    return np.maximum(1, np.ceil(dt / DEFAULT_PLANT_SUBSTEP_S - 1e-9)).astype(np.int64)


def _free_run(p: np.ndarray, x0: np.ndarray, n: np.ndarray, t: np.ndarray) -> np.ndarray:
    """States at the samples t (len K) from x0 at t[0], row k of n held over [t_k, t_k+1)."""
    dt = np.diff(t)
    out = np.full((len(t), 6), np.nan)
    drive_open_loop(p, np.asarray(x0, dtype=float), np.ascontiguousarray(n[:-1]), dt, _substeps(dt),
                    0.0, 0.0, out)
    return out


def nrmse(measured: np.ndarray, simulated: np.ndarray) -> float:
    span = float(np.max(measured) - np.min(measured))
    rmse = float(np.sqrt(np.mean((simulated - measured) ** 2)))
    if not math.isfinite(rmse):
        return math.inf
    return rmse / span if span > 0.0 else math.inf


# ---------------------------------------------------------------------------------------------
# Coverage: which manoeuvres the log holds


def coverage(log: TrialLog, n_max_rps: float) -> dict[str, float]:
    """Seconds of each manoeuvre kind found in the log (thresholds relative to n_max and to the
    log's own speed and yaw-rate ranges), and the number of distinct ahead levels."""
    t = log.time_s
    dt = np.diff(t, append=t[-1] + np.median(np.diff(t)))
    nl, nr = log.n_left_rps, log.n_right_rps
    u, r = log.u_mps, log.r_radps
    u_top = max(float(np.percentile(np.abs(u), 99)), 1e-6)
    r_top = max(float(np.percentile(np.abs(r), 99)), 1e-6)
    lo = 0.05 * n_max_rps
    rest = (np.abs(nl) < lo) & (np.abs(nr) < lo)
    astern = (nl < -0.3 * n_max_rps) & (nr < -0.3 * n_max_rps)
    spin = (nl * nr < 0.0) & (np.abs(nl + nr) < 0.3 * (np.abs(nl) + np.abs(nr)))
    spin_port = spin & (r > 0.3 * r_top)
    spin_stbd = spin & (r < -0.3 * r_top)
    moving = u > 0.3 * u_top
    turn_port = moving & (r > 0.2 * r_top) & (nr > nl)
    turn_stbd = moving & (r < -0.2 * r_top) & (nl > nr)
    straight = (np.abs(nl - nr) < 0.1 * n_max_rps) & (nl > 0.15 * n_max_rps)
    # Distinct steady ahead levels: 10 % bins of the common-mode speed, held >= 3 s each.
    levels = 0
    if np.any(straight):
        mean = 0.5 * (nl + nr)
        bins = np.floor(mean[straight] / (0.1 * n_max_rps)).astype(int)
        secs = {}
        for b, d in zip(bins, dt[straight], strict=True):
            secs[b] = secs.get(b, 0.0) + d
        held = sorted(b for b, s in secs.items() if s >= 3.0)
        # bins closer than 2 apart count as one level
        last = None
        for b in held:
            if last is None or b - last >= 2:
                levels += 1
                last = b
    # Zig-zag: sign changes of r at speed with |r| reaching 0.2 r_top between them.
    sign_changes = 0
    state = 0
    for ri, mv in zip(r, moving, strict=True):
        if not mv:
            continue
        s = 1 if ri > 0.2 * r_top else (-1 if ri < -0.2 * r_top else 0)
        if s != 0 and s != state:
            if state != 0:
                sign_changes += 1
            state = s
    return {
        "rest_s": float(np.sum(dt[rest])),
        "ahead_levels": float(levels),
        "astern_s": float(np.sum(dt[astern])),
        "spin_port_s": float(np.sum(dt[spin_port])),
        "spin_starboard_s": float(np.sum(dt[spin_stbd])),
        "turn_port_s": float(np.sum(dt[turn_port])),
        "turn_starboard_s": float(np.sum(dt[turn_stbd])),
        "yaw_sign_changes_at_speed": float(sign_changes),
    }


def missing_manoeuvres(cov: dict[str, float]) -> dict[str, str]:
    """Manoeuvre -> what is missing, by the thresholds of the coverage check."""
    out = {}
    if cov["rest_s"] < 3.0:
        out["rest"] = f"{cov['rest_s']:.1f} s with both propellers stopped (need 3 s)"
    if cov["ahead_levels"] < 2:
        out["acceleration"] = f"{cov['ahead_levels']:.0f} steady ahead level(s) (need 2, each held 3 s)"
    if cov["astern_s"] < 3.0:
        out["reverse"] = f"{cov['astern_s']:.1f} s with both propellers astern (need 3 s)"
    if min(cov["spin_port_s"], cov["spin_starboard_s"]) < 3.0:
        out["turn-in-place"] = (f"{cov['spin_port_s']:.1f} s spinning to port and "
                                f"{cov['spin_starboard_s']:.1f} s to starboard (need 3 s each)")
    if min(cov["turn_port_s"], cov["turn_starboard_s"]) < 5.0:
        out["turning-circle"] = (f"{cov['turn_port_s']:.1f} s turning to port at speed and "
                                 f"{cov['turn_starboard_s']:.1f} s to starboard (need 5 s each)")
    if cov["yaw_sign_changes_at_speed"] < 3:
        out["zig-zag"] = (f"{cov['yaw_sign_changes_at_speed']:.0f} reversals of the yaw rate at speed "
                          "(need 3)")
    return out


# ---------------------------------------------------------------------------------------------
# Actuator: lag and rate limit


def fit_actuator(log: TrialLog, n_max_rps: float) -> dict[str, Any]:
    """Propeller lag and rate limit (see the module docstring)."""
    t = log.time_s
    dt = np.diff(t)
    n = log.propellers
    # Largest rate of the applied speeds, robust to tachometer noise (3-sample median first).
    from scipy.ndimage import median_filter

    smooth = median_filter(n, size=(3, 1), mode="nearest")
    rates = np.abs(np.diff(smooth, axis=0)) / dt[:, None]
    observed = float(np.percentile(rates, 99.9)) if rates.size else 1.0
    observed = max(observed, 1e-3)
    if not log.has_commands:
        return {"source": "applied speeds (no command columns): rate limit = largest observed rate, "
                          "lag not observable (0)",
                "ndot_max_rps2": observed, "prop_lag_s": 0.0, "rms_error_rps": float("nan")}
    cmd = np.ascontiguousarray(log.commands.T)
    p = np.zeros(L.N_VESSEL_SLOTS)
    p[L.P_N_MAX] = n_max_rps
    buf = np.empty(len(t))

    def simulate(theta: np.ndarray) -> np.ndarray:
        p[L.P_LAG_S] = max(theta[0], 0.0)
        p[L.P_NDOT_MAX] = max(theta[1], 1e-3)
        out = np.empty_like(n)
        for j in range(2):
            actuate_sequence(cmd[j], float(n[0, j]), p, dt, buf)
            out[:, j] = buf
        return out

    def residuals(theta: np.ndarray) -> np.ndarray:
        return (simulate(theta) - n).ravel()

    best = None
    for lag0 in (0.02, 0.2, 1.0):
        sol = least_squares(residuals, np.array([lag0, observed * 1.2]), bounds=([0.0, 1e-3], [10.0, 1e4]),
                            x_scale=np.array([0.1, observed]), loss="soft_l1", f_scale=0.5)
        if best is None or sol.cost < best.cost:
            best = sol
    lag, ndot = float(best.x[0]), float(best.x[1])
    rms = float(np.sqrt(np.mean(residuals(best.x) ** 2)))
    return {"source": "commanded vs applied speeds (least squares through the actuator block)",
            "ndot_max_rps2": ndot, "prop_lag_s": lag, "rms_error_rps": rms}


# ---------------------------------------------------------------------------------------------
# The fit


@dataclass
class _Problem:
    """Everything the residual function needs (built once)."""

    p0: np.ndarray
    names: list[str]
    scales: np.ndarray
    seg_bounds: list[tuple[int, int]]
    t: np.ndarray
    n: np.ndarray
    meas: np.ndarray          # (K, 3)
    sigma: np.ndarray         # (3,)
    continuity_weight: float
    rho_index: int            # index of m_vr's correlation parameter in theta

    def model(self, theta: np.ndarray) -> np.ndarray:
        p = self.p0.copy()
        values = theta[: len(self.names)] * self.scales
        for name, value in zip(self.names, values, strict=True):
            p[_SLOT[name]] = value
        if self.rho_index >= 0:  # m_vr = rho sqrt(m_v m_r): a positive definite mass matrix always
            rho = values[self.rho_index] / self.scales[self.rho_index]
            p[L.P_M_VR] = rho * math.sqrt(p[L.P_M_V] * p[L.P_M_R])
        return p

    def physical(self, theta: np.ndarray) -> np.ndarray:
        p = self.model(theta)
        return np.array([p[_SLOT[name]] for name in self.names])

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        p = self.model(theta)
        n_model = len(self.names)
        res = []
        cont = []
        big = 1e3
        prev_end = None
        for i, (a, b) in enumerate(self.seg_bounds):
            x0 = np.zeros(6)
            x0[3:6] = theta[n_model + 3 * i: n_model + 3 * i + 3] * self.sigma * 10.0
            sim = _free_run(p, x0, self.n[a:b + 1], self.t[a:b + 1])
            err = (sim[:-1, 3:6] - self.meas[a:b]) / self.sigma
            err = np.where(np.isfinite(err), err, big)
            res.append(err.ravel())
            if prev_end is not None:
                c = (prev_end - x0[3:6]) / self.sigma * self.continuity_weight
                cont.append(np.where(np.isfinite(c), c, big))
            prev_end = sim[-1, 3:6]
        return np.concatenate(res + cont)


def _segments(k: int, t: np.ndarray, segment_s: float) -> list[tuple[int, int]]:
    """Contiguous [a, b) index ranges of about segment_s each (the last absorbs the rest); b is
    also the index of the next segment's start."""
    bounds = []
    a = 0
    while a < k - 1:
        b = int(np.searchsorted(t, t[a] + segment_s))
        b = min(max(b, a + 2), k - 1)
        if k - 1 - b < 10:  # too short a remainder: extend this one to the end
            b = k - 1
        bounds.append((a, b))
        a = b
    return bounds


def _equation_error(t, u, v, r, nl, nr, m_u, d0, sigma) -> dict[str, float]:
    """The start: linear least squares of the three model rows on smoothed accelerations."""
    dt = float(np.median(np.diff(t)))
    win = max(5, int(round(1.0 / dt)) | 1)
    us, vs, rs = (savgol_filter(x, win, 3) for x in (u, v, r))
    du, dv, dr = (savgol_filter(x, win, 3, deriv=1, delta=dt) for x in (u, v, r))
    fa_l, fs_l = _phis(nl)
    fa_r, fs_r = _phis(nr)
    fa, fs = fa_l + fa_r, fs_l + fs_r
    ga, gs = fa_r - fa_l, fs_r - fs_l
    one = np.ones_like(u)
    inf = np.inf
    # Sway: m_v dv + m_vr dr + (Y_v + Y_uv |u|) v + Y_r r + Y_vv |v|v - tau_y = -m_u u r
    a = np.column_stack([dv, dr, vs, rs, np.abs(vs) * vs, -one, np.abs(us) * vs])
    sw = lsq_linear(a, -m_u * us * rs, bounds=([0.2 * m_u, -inf, 0, -inf, 0, -inf, 0],
                                               [20 * m_u, inf, inf, inf, inf, inf, inf]))
    m_v, m_vr, y_v, y_r, y_vv, tau_y, y_uv = sw.x
    # Surge: m_u du - (m_v v + m_vr r) r = -X_u u - X_uu |u|u + K_a fa + K_s fs + tau_x
    a = np.column_stack([-us, -np.abs(us) * us, fa, fs, one])
    sg = lsq_linear(a, m_u * du - (m_v * vs + m_vr * rs) * rs,
                    bounds=([0, 0, 1e-9, 1e-9, -inf], [inf, inf, inf, inf, inf]))
    x_u, x_uu, k_a, k_s, tau_x = sg.x
    # Yaw (t_p = 0): m_r dr + (N_v + N_uv |u|) v + (N_r + N_ur |u|) r + N_rr |r|r - tau_n
    #               = (m_u - m_v) u v - m_vr u r - m_vr dv + d0 (k_a ga + k_s gs)
    a = np.column_stack([dr, vs, rs, np.abs(rs) * rs, -one, np.abs(us) * vs, np.abs(us) * rs])
    rhs = (m_u - m_v) * us * vs - m_vr * us * rs - m_vr * dv + d0 * (k_a * ga + k_s * gs)
    yw = lsq_linear(a, rhs, bounds=([1e-6, -inf, 0, 0, -inf, -inf, 0], [inf, inf, inf, inf, inf, inf, inf]))
    m_r, n_v, n_r, n_rr, tau_n, n_uv, n_ur = yw.x
    lim = 0.8 * math.sqrt(m_v * m_r)
    return {"m_v_kg": m_v, "m_r_kgm2": m_r, "m_vr_kgm": float(np.clip(m_vr, -lim, lim)), "x_u_kgps": x_u,
            "x_uu_kgpm": x_uu, "y_v_kgps": y_v, "y_vv_kgpm": y_vv, "y_r_kgmps": y_r, "n_v_kgmps": n_v,
            "n_r_kgm2ps": n_r, "n_rr_kgm2": n_rr, "k_ahead_ns2": k_a, "k_astern_ns2": k_s,
            "disturbance_x_n": tau_x, "disturbance_y_n": tau_y, "disturbance_n_nm": tau_n,
            "y_uv_kgpm": y_uv, "n_uv_kg": n_uv, "n_ur_kgm": n_ur}


def _natural_scales(log: TrialLog, m_u: float, d0: float, length: float, k_a: float, n_peak: float
                    ) -> dict[str, float]:
    """Each parameter's value at which it contributes its row's force scale at the log's largest
    regressor (surge: full ahead thrust; sway: the centripetal force; yaw: full thrust x d0)."""
    u_ref = max(float(np.percentile(np.abs(log.u_mps), 99)), 0.05)
    v_ref = max(float(np.percentile(np.abs(log.v_mps), 99)), 0.05 * u_ref)
    r_ref = max(float(np.percentile(np.abs(log.r_radps), 99)), 1e-3)
    f_u = 2.0 * k_a * n_peak**2
    f_v = max(m_u * u_ref * r_ref, 0.05 * f_u)
    m_n = d0 * f_u
    return {
        "m_v_kg": m_u, "m_r_kgm2": m_u * length**2 / 12.0, "m_vr_kgm": 1.0,
        "x_u_kgps": f_u / u_ref, "x_uu_kgpm": f_u / u_ref**2, "y_v_kgps": f_v / v_ref,
        "y_vv_kgpm": f_v / v_ref**2, "y_r_kgmps": f_v / r_ref, "n_v_kgmps": m_n / v_ref,
        "n_r_kgm2ps": m_n / r_ref, "n_rr_kgm2": m_n / r_ref**2, "k_ahead_ns2": k_a,
        "k_astern_ns2": k_a, "disturbance_x_n": f_u, "disturbance_y_n": f_v, "disturbance_n_nm": m_n,
        "y_uv_kgpm": f_v / (u_ref * v_ref), "n_uv_kg": m_n / (u_ref * v_ref),
        "n_ur_kgm": m_n / (u_ref * r_ref),
    }


def identify(log: TrialLog, *, length_m: float, beam_m: float, n_max_rps: float | None = None,
             surge_mass_kg: float | None = None, prop_half_spacing_m: float | None = None,
             holdout_fraction: float = 0.3, segment_s: float = 15.0, max_relative_se: float = 0.25,
             fixed: dict[str, float] | None = None, name: str = "identified") -> IdentificationResult:
    """Fit the general model to `log` (module docstring). `fixed`: parameters the user sets by
    hand instead (e.g. k_astern_ns2 for a boat that cannot reverse); they are not fitted."""
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    fixed = dict(fixed or {})
    for key in fixed:
        if key not in FIT_PARAMETERS:
            raise ParameterError(key, fixed[key], f"one of the fitted parameters {sorted(FIT_PARAMETERS)}",
                                 "identify.fixed")
    if not 0.05 <= holdout_fraction <= 0.6:
        raise ParameterError("holdout_fraction", holdout_fraction, "a fraction in [0.05, 0.6]", "identify")
    n_peak = float(np.max(np.abs(log.propellers)))
    if n_max_rps is None:
        n_max_rps = max(n_peak, float(np.max(np.abs(log.commands))) if log.has_commands else 0.0)
    if not (math.isfinite(n_max_rps) and n_max_rps > 0.0):
        raise ParameterError("n_max_rps", n_max_rps, "a propeller speed limit > 0", "identify")
    m_u = surge_mass_kg if surge_mass_kg is not None else HULL_DENSITY_KGPM3 * length_m**2 * beam_m
    d0 = prop_half_spacing_m if prop_half_spacing_m is not None else LEVER_ARM_BEAM_FRACTION * beam_m
    # Validate the geometry and limits early (through the vessel dataclass's own checks).
    GeneralVesselParams(m_u_kg=m_u, m_v_kg=m_u, m_r_kgm2=m_u, length_m=length_m, beam_m=beam_m,
                        prop_half_spacing_m=d0, n_max_rps=n_max_rps, ndot_max_rps2=1.0, k_ahead_ns2=1.0,
                        k_astern_ns2=1.0, x_u_kgps=1.0, name=name)

    cov = coverage(log, n_max_rps)
    missing = missing_manoeuvres(cov)
    need = {p: m for p, m in FIT_PARAMETERS.items() if m in missing and p not in fixed}
    if need:
        raise IdentificationError(_refusal(log.source, need, missing), need)

    k_total = len(log)
    k_split = int(round((1.0 - holdout_fraction) * k_total))
    fit_log = log.slice(0, k_split)
    val_log = log.slice(k_split, k_total)
    t = fit_log.time_s
    meas = np.column_stack([fit_log.u_mps, fit_log.v_mps, fit_log.r_radps])
    sigma = np.array([max(noise_std(meas[:, j]), 1e-3 * (np.ptp(meas[:, j]) + 1e-9)) for j in range(3)])
    actuator = fit_actuator(log, n_max_rps)

    start = _equation_error(t, *meas.T, fit_log.n_left_rps, fit_log.n_right_rps, m_u, d0, sigma)
    start.update(fixed)
    natural = _natural_scales(fit_log, m_u, d0, length_m, start["k_ahead_ns2"], n_peak)
    natural["m_vr_kgm"] = math.sqrt(start["m_v_kg"] * start["m_r_kgm2"])

    template = GeneralVesselParams(
        m_u_kg=m_u, m_v_kg=m_u, m_r_kgm2=m_u, length_m=length_m, beam_m=beam_m, prop_half_spacing_m=d0,
        n_max_rps=n_max_rps, ndot_max_rps2=1.0, k_ahead_ns2=1.0, k_astern_ns2=1.0, x_u_kgps=1.0,
        name=name).as_array()
    for key, value in fixed.items():
        template[_SLOT[key]] = value
    names = [p for p in FIT_PARAMETERS if p not in fixed]
    scales = np.array([max(abs(start[n]), 0.05 * natural[n]) if n != "m_vr_kgm" else 1.0 for n in names])
    rho_index = names.index("m_vr_kgm") if "m_vr_kgm" in names else -1
    theta_model = np.array([start[n] / s for n, s in zip(names, scales, strict=True)])
    if rho_index >= 0:
        theta_model[rho_index] = start["m_vr_kgm"] / math.sqrt(start["m_v_kg"] * start["m_r_kgm2"])
    seg = _segments(len(t), t, segment_s)
    n_log = fit_log.propellers
    prob = _Problem(template, names, scales, seg, t, n_log, meas, sigma, 3.0, rho_index)
    theta_x0 = np.concatenate([meas[a] / (sigma * 10.0) for a, _b in seg])
    theta0 = np.concatenate([theta_model, theta_x0])
    lower = np.full(theta0.size, -np.inf)
    upper = np.full(theta0.size, np.inf)
    for i, n in enumerate(names):
        if n in _NONNEG:
            lower[i] = 0.0
        elif n in _POSITIVE:
            lower[i] = 1e-3
        if i == rho_index:
            lower[i], upper[i] = -0.95, 0.95
    theta0 = np.clip(theta0, lower + 1e-9 * (np.isfinite(lower)), upper - 1e-9 * (np.isfinite(upper)))
    sparsity = _sparsity(len(names), seg)
    sol = least_squares(prob.residuals, theta0, bounds=(lower, upper), jac_sparsity=sparsity,
                        x_scale="jac", method="trf", max_nfev=200, xtol=1e-8, ftol=1e-8)

    # Standard errors: cov = s^2 (J^T J)^-1 over all unknowns; model parameters transformed to
    # physical units through the numerical Jacobian of theta -> parameters.
    jac = sol.jac.toarray() if hasattr(sol.jac, "toarray") else np.asarray(sol.jac)
    m_res, n_unk = jac.shape
    dof = max(m_res - n_unk, 1)
    s2 = 2.0 * sol.cost / dof
    jtj = jac.T @ jac
    try:
        cov_theta = s2 * np.linalg.pinv(jtj, rcond=1e-12)
    except np.linalg.LinAlgError:  # pragma: no cover - pinv of a finite matrix converges
        cov_theta = np.full_like(jtj, np.inf)
    n_model = len(names)
    g = np.empty((n_model, n_model))
    base = prob.physical(sol.x)
    for j in range(n_model):
        step = 1e-6 * max(abs(sol.x[j]), 1e-3)
        x1 = sol.x.copy()
        x1[j] += step
        g[:, j] = (prob.physical(x1) - base) / step
    cov_phys = g @ cov_theta[:n_model, :n_model] @ g.T
    se = np.sqrt(np.maximum(np.diag(cov_phys), 0.0))
    nat = np.array([natural[n] for n in names])
    jm = jac[:, :n_model] * (nat / np.maximum(np.abs(np.diag(g)), 1e-300))
    sv = np.linalg.svd(jm, compute_uv=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf

    params: dict[str, FittedParameter] = {}
    for i, n in enumerate(names):
        floor = 0.05 * natural[n]
        value = float(base[i])
        ident = bool(math.isfinite(se[i]) and se[i] <= max_relative_se * max(abs(value), floor))
        params[n] = FittedParameter(n, value, float(se[i]), float(floor), ident, FIT_PARAMETERS[n])
    bad = {n: FIT_PARAMETERS[n] for n, fp in params.items() if not fp.identified}
    if bad:
        raise IdentificationError(_refusal(log.source, bad, {}, params), bad)

    p_fit = prob.model(sol.x)
    values = {n: float(p_fit[_SLOT[n]]) for n in FIT_PARAMETERS}
    vessel = GeneralVesselParams(
        m_u_kg=m_u, length_m=length_m, beam_m=beam_m, prop_half_spacing_m=d0, n_max_rps=n_max_rps,
        ndot_max_rps2=float(min(max(actuator["ndot_max_rps2"], 1e-3), 1e4)),
        prop_lag_s=float(min(actuator["prop_lag_s"], 10.0)), thrust_deduction=0.0, name=name, **values)

    validation = _validate(vessel, val_log)
    fit_trace = _validate(vessel, fit_log)
    return IdentificationResult(
        vessel=vessel, parameters=params, validation=validation, fit_nrmse=fit_trace.nrmse,
        noise_std=dict(zip(CHANNELS, sigma.tolist(), strict=True)), actuator=actuator, coverage=cov,
        scale={"surge_mass_kg": m_u, "surge_mass_source": "given" if surge_mass_kg is not None else
               f"estimate {HULL_DENSITY_KGPM3:g} kg/m^3 x L^2 x B",
               "prop_half_spacing_m": d0, "prop_half_spacing_source": "given" if prop_half_spacing_m
               is not None else f"estimate {LEVER_ARM_BEAM_FRACTION:g} x beam",
               "thrust_deduction": "fixed at 0 (absorbed into the thrust coefficients)",
               "fixed_by_user": dict(fixed)},
        stats={"source": log.source, "condition_number": condition, "cost": float(sol.cost),
               "nfev": int(sol.nfev), "segments": len(seg), "status": sol.message,
               "wall_s": time.perf_counter() - t_start, "cpu_s": time.process_time() - cpu_start,
               "start": start},
        fit_trace=fit_trace,
    )


def _sparsity(n_model: int, seg: list[tuple[int, int]]):
    n_seg = len(seg)
    rows = sum(3 * (b - a) for a, b in seg) + 3 * (n_seg - 1)
    s = lil_matrix((rows, n_model + 3 * n_seg), dtype=int)
    s[:, :n_model] = 1
    r0 = 0
    for i, (a, b) in enumerate(seg):
        s[r0:r0 + 3 * (b - a), n_model + 3 * i: n_model + 3 * i + 3] = 1
        r0 += 3 * (b - a)
    for i in range(1, n_seg):
        s[r0:r0 + 3, n_model + 3 * (i - 1): n_model + 3 * (i + 1)] = 1
        r0 += 3
    return s


def _validate(vessel: GeneralVesselParams, part: TrialLog) -> Validation:
    p = vessel.as_array()
    x0 = part.states[0].copy()
    sim = _free_run(p, x0, part.propellers, part.time_s)
    meas = np.column_stack([part.u_mps, part.v_mps, part.r_radps])
    out = {c: nrmse(meas[:, j], sim[:, 3 + j]) for j, c in enumerate(CHANNELS)}
    return Validation(part.time_s.copy(), meas, sim[:, 3:6].copy(), out, float(part.time_s[0]))


def _refusal(source: str, need: dict[str, str], missing: dict[str, str],
             params: dict[str, FittedParameter] | None = None) -> str:
    by_manoeuvre: dict[str, list[str]] = {}
    for p, m in need.items():
        by_manoeuvre.setdefault(m, []).append(p)
    lines = [f"{source}: the log cannot identify {len(need)} parameter(s) of the general model:"]
    for m, plist in by_manoeuvre.items():
        why = missing.get(m)
        if why is None and params is not None:
            why = "; ".join(f"{p} = {params[p].value:.4g} +- {params[p].std_error:.2g}" for p in plist)
            why = f"standard errors too large ({why})"
        lines.append(f"  missing manoeuvre '{m}' ({MANOEUVRE_HELP.get(m, m)}): {why}; "
                     f"parameters {', '.join(plist)}")
    lines.append("Run the missing manoeuvre(s) of `usv-salvage trials` and log them, or fix these "
                 "parameters by hand (identify --fix NAME=VALUE).")
    return "\n".join(lines)
