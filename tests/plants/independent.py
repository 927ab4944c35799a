"""An independent twin-propeller boat simulator (a test fixture; nothing of usv_salvage's vessel
kernels is used), with a structure deliberately different from the package's general model.

Rigid body plus added mass in surge, sway and yaw with the centre of gravity off the origin
(Fossen 2011, ch. 6: M nu_r' + C_RB(nu_r) nu_r + C_A(nu_r) nu_r + D(nu_r) = tau, in velocities
relative to a constant irrotational current), and, where the general model has none:
- surge resistance from the ITTC-1957 friction line with a form factor plus a wave-making term
  that rises with the Froude number as Fn^4 and levels off past the hump, 30 % higher astern,
  and a small laminar linear term (not linear + quadratic in u);
- speed-dependent hull lift in sway and yaw (|u| v, |u| r; the lift's centre aft of the centre
  of gravity keeps the hull straight-line stable against its Munk moment) and cross-flow drag
  integrated over
  the hull length by strip theory (8-point Gauss-Legendre: |v + x r| (v + x r), which holds
  |v|v, |v|r, |r|v and |r|r couplings);
- propeller thrust depending on the advance ratio J = (1 - w)(u - y_p r) / (|n| D) of each
  propeller at its own lateral position, with different open-water curves ahead and astern, and
  a port propeller weaker than the starboard one;
- a motor that slews its set point at a rate limit and follows it with a first-order lag (the
  other order than the package's actuator block), the thrust taken from the lagged speed at every
  integration sub-step, and the applied speed reported as the mean over the control period;
- a constant body-frame disturbance (the boat drifts slowly ahead with zero thrust);
- RK4 at 0.01 s.
Two sizes: `cat-2m` (a 2 m, 78 kg catamaran) and `mono-5m` (a 5 m, 650 kg monohull).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numba
import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True)
class HullSpec:
    name: str
    length_m: float
    beam_m: float
    hulls: int                   # 1 monohull, 2 catamaran (each hull gets the strip cross-flow)
    draft_m: float
    mass_kg: float
    x_g_m: float
    iz_kgm2: float
    a11_kg: float
    a22_kg: float
    a26_kgm: float
    a66_kgm2: float
    wetted_area_m2: float
    form_factor: float
    wave_coeff: float
    fn_hump: float
    x_lin_nspm: float
    astern_drag_factor: float
    y_v0: float
    y_uv: float
    y_r0: float
    n_v0: float
    n_uv: float
    n_r0: float
    n_ur: float
    cross_flow_cd: float
    prop_d_m: float
    kt0_ahead: float
    kt1_ahead: float
    kt0_astern: float
    kt1_astern: float
    wake: float
    thrust_deduction: float
    prop_y_m: float
    eff_left: float
    eff_right: float
    n_max_rps: float
    slew_rps2: float
    motor_lag_s: float
    fx_n: float
    fy_n: float
    fn_nm: float
    rho_kgpm3: float = 1025.0
    nu_m2ps: float = 1.19e-6

    def packed(self) -> np.ndarray:
        values = [v for k, v in asdict(self).items() if k != "name"]
        return np.array(values, dtype=float)


(I_L, I_B, I_HULLS, I_T, I_M, I_XG, I_IZ, I_A11, I_A22, I_A26, I_A66, I_S, I_K, I_CW, I_FNH, I_XLIN,
 I_ASTERN, I_YV0, I_YUV, I_YR0, I_NV0, I_NUV, I_NR0, I_NUR, I_CD, I_D, I_KT0A, I_KT1A, I_KT0S, I_KT1S,
 I_W, I_TD, I_YP, I_EFFL, I_EFFR, I_NMAX, I_SLEW, I_LAG, I_FX, I_FY, I_FN, I_RHO, I_NU) = range(43)


@numba.njit(cache=True)
def _thrust(n, u_axial, c, eff):
    if n == 0.0:
        return 0.0
    d = c[I_D]
    j = u_axial / (abs(n) * d)
    if n > 0.0:
        kt = max(c[I_KT0A] - c[I_KT1A] * j, -0.05)
        return eff * c[I_RHO] * d**4 * kt * n * n
    kt = max(c[I_KT0S] + c[I_KT1S] * j, -0.05)   # astern: moving ahead loads the propeller more
    return -eff * c[I_RHO] * d**4 * kt * n * n


@numba.njit(cache=True)
def _accel(u, v, r, psi, n_l, n_r, cur_x, cur_y, c, gl_x, gl_w):
    cs = math.cos(psi)
    sn = math.sin(psi)
    uc = cur_x * cs + cur_y * sn
    vc = -cur_x * sn + cur_y * cs
    ur = u - uc
    vr = v - vc
    rho = c[I_RHO]
    m = c[I_M]
    xg = c[I_XG]
    # Resistance: ITTC-57 friction (Re floored at 1e5) with form factor, wave term, laminar term.
    length = c[I_L]
    re = max(abs(ur) * length / c[I_NU], 1e5)
    cf = 0.075 / (math.log10(re) - 2.0) ** 2
    fn = abs(ur) / math.sqrt(9.81 * length)
    cw = c[I_CW] * fn**4 / (1.0 + (fn / c[I_FNH]) ** 4)
    ct = (1.0 + c[I_K]) * cf + cw
    if ur < 0.0:
        ct *= c[I_ASTERN]
    x_res = -0.5 * rho * c[I_S] * ct * abs(ur) * ur - c[I_XLIN] * ur
    # Hull lift (speed dependent) and strip-theory cross-flow drag.
    y_h = -(c[I_YV0] + c[I_YUV] * abs(ur)) * vr - c[I_YR0] * r
    n_h = -(c[I_NV0] + c[I_NUV] * abs(ur)) * vr - (c[I_NR0] + c[I_NUR] * abs(ur)) * r
    half = 0.5 * length
    q = 0.5 * rho * c[I_T] * c[I_CD] * c[I_HULLS]
    y_cf = 0.0
    n_cf = 0.0
    for i in range(gl_x.shape[0]):
        xi = half * gl_x[i]
        vl = vr + xi * r
        f = q * abs(vl) * vl * half * gl_w[i]
        y_cf -= f
        n_cf -= xi * f
    # Propellers at +-y_p (left = port = +y), each with its own inflow.
    yp = c[I_YP]
    w1 = 1.0 - c[I_W]
    t_l = _thrust(n_l, w1 * (ur - yp * r), c, c[I_EFFL])
    t_r = _thrust(n_r, w1 * (ur + yp * r), c, c[I_EFFR])
    tau_x = (1.0 - c[I_TD]) * (t_l + t_r) + c[I_FX]
    tau_n = yp * (t_r - t_l) + c[I_FN]
    tau_y = c[I_FY]
    # M nu_r' = tau + rhs(C) + D  (C_RB + C_A of Fossen's 3-DOF model with x_g)
    m11 = m + c[I_A11]
    m22 = m + c[I_A22]
    m23 = m * xg + c[I_A26]
    m33 = c[I_IZ] + c[I_A66]
    f_u = (m22 * vr + m23 * r) * r + x_res + tau_x
    f_v = -m11 * ur * r + y_h + y_cf + tau_y
    f_r = (m11 - m22) * ur * vr - m23 * ur * r + n_h + n_cf + tau_n
    det = m22 * m33 - m23 * m23
    dur = f_u / m11
    dvr = (m33 * f_v - m23 * f_r) / det
    dr = (m22 * f_r - m23 * f_v) / det
    # Over-ground body velocities: the current's body-frame components turn with the boat.
    return dur + r * vc, dvr - r * uc, dr


@numba.njit(cache=True)
def _step(x, nact, nset, cmd_l, cmd_r, dt, cur_x, cur_y, c, gl_x, gl_w, h):
    """Motor set points slew towards the (saturated) commands, the motors lag behind them, and the
    hull is integrated by RK4 at sub-step h with the lagged speeds. Returns the mean applied
    speeds over the period."""
    n_max = c[I_NMAX]
    dn = c[I_SLEW] * dt
    for i, cmd in enumerate((cmd_l, cmd_r)):
        target = min(max(cmd, -n_max), n_max)
        nset[i] += min(max(target - nset[i], -dn), dn)
    n_sub = max(1, int(round(dt / h)))
    hs = dt / n_sub
    decay = math.exp(-hs / c[I_LAG])
    mean_l = 0.0
    mean_r = 0.0
    for _ in range(n_sub):
        nl = nact[0]
        nr = nact[1]
        mean_l += nl / n_sub
        mean_r += nr / n_sub
        psi, u, v, r = x[2], x[3], x[4], x[5]
        k = np.empty((4, 6))
        for s in range(4):
            if s == 0:
                a = 0.0
            elif s == 3:
                a = hs
            else:
                a = 0.5 * hs
            if s == 0:
                ps, us, vs, rs = psi, u, v, r
            else:
                ps = psi + a * k[s - 1, 2]
                us = u + a * k[s - 1, 3]
                vs = v + a * k[s - 1, 4]
                rs = r + a * k[s - 1, 5]
            du, dv, dr = _accel(us, vs, rs, ps, nl, nr, cur_x, cur_y, c, gl_x, gl_w)
            k[s, 0] = us * math.cos(ps) - vs * math.sin(ps)
            k[s, 1] = us * math.sin(ps) + vs * math.cos(ps)
            k[s, 2] = rs
            k[s, 3] = du
            k[s, 4] = dv
            k[s, 5] = dr
        for j in range(6):
            x[j] += hs / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
        nact[0] = nset[0] + (nact[0] - nset[0]) * decay
        nact[1] = nset[1] + (nact[1] - nset[1]) * decay
    return mean_l, mean_r


class IndependentPlant:
    """A `usv_salvage.sim.Plant` (reset / step) around the kernels above."""

    substep_s = 0.01

    def __init__(self, spec: HullSpec) -> None:
        self.spec = spec
        self._c = spec.packed()
        self._x = np.zeros(6)
        self._nact = np.zeros(2)
        self._nset = np.zeros(2)

    def __reduce__(self):
        return (IndependentPlant, (self.spec,))

    def reset(self, state, propellers_rps=(0.0, 0.0)) -> None:
        self._x[:] = np.asarray(state, dtype=float)
        self._nact[:] = propellers_rps
        self._nset[:] = propellers_rps

    def step(self, t_s, n_left_cmd_rps, n_right_cmd_rps, dt_s, environment):
        cur = environment.current_at(t_s) if hasattr(environment, "current_at") else (
            environment.current_x_mps, environment.current_y_mps)
        n_l, n_r = _step(self._x, self._nact, self._nset, float(n_left_cmd_rps), float(n_right_cmd_rps),
                         float(dt_s), float(cur[0]), float(cur[1]), self._c, _GL_X, _GL_W, self.substep_s)
        if not np.all(np.isfinite(self._x)):
            raise FloatingPointError(f"t = {t_s + dt_s:.2f} s: independent plant state non-finite")
        return self._x, n_l, n_r


CAT_2M = HullSpec(
    name="cat-2m", length_m=2.0, beam_m=1.08, hulls=2, draft_m=0.17, mass_kg=78.0, x_g_m=0.08,
    iz_kgm2=78.0 * (0.27 * 2.0) ** 2, a11_kg=4.7, a22_kg=70.0, a26_kgm=6.0, a66_kgm2=18.0,
    wetted_area_m2=1.9, form_factor=0.3, wave_coeff=0.16, fn_hump=0.45, x_lin_nspm=2.0,
    astern_drag_factor=1.3, y_v0=20.0, y_uv=110.0, y_r0=3.0, n_v0=2.0, n_uv=-77.0, n_r0=15.0, n_ur=8.0,
    cross_flow_cd=1.0, prop_d_m=0.15, kt0_ahead=0.55, kt1_ahead=0.34, kt0_astern=0.33,
    kt1_astern=0.25, wake=0.1, thrust_deduction=0.05, prop_y_m=0.40, eff_left=0.97, eff_right=1.0,
    n_max_rps=20.0, slew_rps2=25.0, motor_lag_s=0.15, fx_n=0.3, fy_n=0.0, fn_nm=0.05,
)

MONO_5M = HullSpec(
    name="mono-5m", length_m=5.0, beam_m=2.0, hulls=1, draft_m=0.35, mass_kg=650.0, x_g_m=-0.2,
    iz_kgm2=650.0 * (0.25 * 5.0) ** 2, a11_kg=32.0, a22_kg=520.0, a26_kgm=-97.0, a66_kgm2=610.0,
    wetted_area_m2=10.8, form_factor=0.2, wave_coeff=0.16, fn_hump=0.45, x_lin_nspm=15.0,
    astern_drag_factor=1.3, y_v0=150.0, y_uv=300.0, y_r0=40.0, n_v0=30.0, n_uv=-350.0, n_r0=400.0,
    n_ur=150.0,
    cross_flow_cd=0.8, prop_d_m=0.22, kt0_ahead=0.50, kt1_ahead=0.33, kt0_astern=0.30,
    kt1_astern=0.2, wake=0.12, thrust_deduction=0.08, prop_y_m=0.60, eff_left=0.98, eff_right=1.0,
    n_max_rps=30.0, slew_rps2=20.0, motor_lag_s=0.25, fx_n=5.0, fy_n=0.0, fn_nm=-3.0,
)

PLANT_SPECS = {s.name: s for s in (CAT_2M, MONO_5M)}


def make_plant(name: str) -> IndependentPlant:
    return IndependentPlant(PLANT_SPECS[name])


def trial_log(plant: IndependentPlant, commands: np.ndarray, dt_s: float, rng: np.random.Generator,
              noise: dict[str, float] | None = None, environment=None):
    """Drive `plant` with the trial plan's commands (K, 2) at dt_s from rest and return the log as
    a dict of columns (the identification's CSV layout), with Gaussian measurement noise on the
    navigation channels and the propeller tachometers; the commands are logged as well."""
    from usv_salvage.sim import Environment

    env = environment if environment is not None else Environment()
    sd = {"pos": 0.02, "heading": 0.005, "u": 0.02, "v": 0.02, "r": 0.005, "n": 0.05}
    sd.update(noise or {})
    k = commands.shape[0]
    states = np.empty((k, 6))
    applied = np.empty((k, 2))
    plant.reset(np.zeros(6), (0.0, 0.0))
    x = np.zeros(6)
    for i in range(k):
        states[i] = x
        x, n_l, n_r = plant.step(i * dt_s, commands[i, 0], commands[i, 1], dt_s, env)
        x = np.array(x)
        applied[i] = (n_l, n_r)
    e = rng.standard_normal((k, 8))
    return {
        "time_s": np.arange(k) * dt_s,
        "x_m": states[:, 0] + sd["pos"] * e[:, 0],
        "y_m": states[:, 1] + sd["pos"] * e[:, 1],
        "heading_rad": states[:, 2] + sd["heading"] * e[:, 2],
        "u_mps": states[:, 3] + sd["u"] * e[:, 3],
        "v_mps": states[:, 4] + sd["v"] * e[:, 4],
        "r_radps": states[:, 5] + sd["r"] * e[:, 5],
        "n_left_rps": applied[:, 0] + sd["n"] * e[:, 6],
        "n_right_rps": applied[:, 1] + sd["n"] * e[:, 7],
        "n_left_cmd_rps": commands[:, 0],
        "n_right_cmd_rps": commands[:, 1],
    }
