"""The path-following closed loop linearised about straight motion: its eigenvalues.

One control period of the closed loop -- guidance law, heading/speed controller, actuators,
vessel over the period -- is a map z_{k+1} = F(z_k) of

    z = (y, psi, u, v, r, n_left, n_right, controller state, the law's own memory)

(cross-track offset from a straight path along +x, heading, body velocities, actual propeller
speeds, the controller's integrals and previous errors, and whatever the law integrates or
estimates: ILOS's integral, ALOS's crab estimate, plos-adaptive's drift angle and water
estimate). The along-track position is left out: a straight path is the same everywhere along
it. F is evaluated with the very compiled kernels the simulator runs (the law's kernel,
``controller.controller_step``, ``model.actuate_propeller``, ``model.advance_components``), so
the linearisation works for any vessel model kind the packed parameter vector describes.

The equilibrium is straight motion at the given speed on the path in calm water: y = psi = v =
r = 0, both propellers at the speed n0 where thrust balances drag (``vessels.cruise_propeller_rps``),
the speed integral holding n0, the law's memory at the value it settles to there. The Jacobian
is a central difference of F; its eigenvalues mu are the closed loop's discrete multipliers
(stable iff all |mu| < 1) and lambda = ln(mu) / dt the equivalent continuous eigenvalues [1/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numba import types

from usv_salvage.controller import C_HAS_PREV, N_CONTROLLER_STATE, controller_step
from usv_salvage.errors import ParameterError
from usv_salvage.guidance import kernels as K
from usv_salvage.model import actuate_propeller, advance_components, vessel_derivative
from usv_salvage.params import G_KVI, G_KVP, TABLE1_GAINS, ControllerGains
from usv_salvage.paths.kernels import path_length
from usv_salvage.sim.simulator import DEFAULT_PLANT_SUBSTEP_S
from usv_salvage.vessels import cruise_propeller_rps

# Layout of z (the law's memory slots follow Z_LAW0).
Z_Y, Z_PSI, Z_U, Z_V, Z_R, Z_N_LEFT, Z_N_RIGHT = range(7)
Z_CS0 = 7  # controller state without its "has a previous error" flag
N_Z_CONTROLLER = N_CONTROLLER_STATE - 1
Z_LAW0 = Z_CS0 + N_Z_CONTROLLER
BASE_STATE_NAMES = ("y_m", "psi_rad", "u_mps", "v_mps", "r_radps", "n_left_rps", "n_right_rps",
                    "speed_integral", "heading_integral", "previous_speed_error_mps",
                    "previous_heading_error_rad")
# Half-length of the straight path the loop is linearised on (the vessel sits at its middle).
_LINE_HALF_LENGTH_M = 1.0e5

_vec = types.Array(types.float64, 1, "C")
_ivec = types.Array(types.int64, 1, "C")
_mat = types.Array(types.float64, 2, "C")
_table = types.Array(types.float64, 2, "C", readonly=True)
_f8 = types.float64
_i8 = types.int64
_PERIOD_SIG = types.void(K.GUIDANCE_KERNEL_TYPE, _vec, _vec, _table, _vec, _vec, _vec, _vec, _ivec,
                         _f8, _f8, _f8, _i8, _vec)
_JAC_SIG = _f8(K.GUIDANCE_KERNEL_TYPE, _vec, _vec, _table, _vec, _vec, _vec, _vec, _ivec,
                _f8, _f8, _f8, _i8, _i8, _vec, _mat)


@numba.njit(_PERIOD_SIG, cache=True, nogil=True)
def closed_loop_period(kernel, gstate, gparams, table, ctx, g, p, z, mem, u_d, s_ref, dt, n_sub, out):
    """F(z): one control period from z on the straight path y = 0 (vessel at x = 0, arc length
    s_ref), written into `out`. gstate and ctx are scratch (overwritten)."""
    y = z[Z_Y]
    psi = z[Z_PSI]
    u = z[Z_U]
    v = z[Z_V]
    r = z[Z_R]
    n_l = z[Z_N_LEFT]
    n_r = z[Z_N_RIGHT]
    cs = np.empty(N_CONTROLLER_STATE)
    for j in range(N_Z_CONTROLLER):
        cs[j] = z[Z_CS0 + j]
    cs[C_HAS_PREV] = 1.0
    for j in range(mem.shape[0]):
        gstate[mem[j]] = z[Z_LAW0 + j]
    # The previous closest point is the foot of the vessel on the line (the followed projection
    # is translation invariant along a straight path).
    gstate[K.GS_HINT] = s_ref
    gstate[K.GS_HINT_X] = 0.0
    gstate[K.GS_HINT_Y] = 0.0
    gstate[K.GS_HINT_GAM] = 0.0
    ctx[K.CTX_U_D] = u_d
    ctx[K.CTX_N_LEFT] = n_l
    ctx[K.CTX_N_RIGHT] = n_r
    for j in range(N_CONTROLLER_STATE):
        ctx[K.CTX_CS0 + j] = cs[j]
    psi_d, _ye, _s, _gam, _kap, _curved, _beta = kernel(gstate, gparams, table, ctx, 0.0, y, psi, u, v, r, dt)
    cmd_l, cmd_r, _e_u, _e_psi, _sat = controller_step(cs, g, p, u_d, psi_d, u, psi, dt)
    n_l = actuate_propeller(cmd_l, n_l, p, dt)
    n_r = actuate_propeller(cmd_r, n_r, p, dt)
    _x, y, psi, u, v, r = advance_components(0.0, y, psi, u, v, r, n_l, n_r, p, 0.0, 0.0, dt, n_sub)
    out[Z_Y] = y
    out[Z_PSI] = psi
    out[Z_U] = u
    out[Z_V] = v
    out[Z_R] = r
    out[Z_N_LEFT] = n_l
    out[Z_N_RIGHT] = n_r
    for j in range(N_Z_CONTROLLER):
        out[Z_CS0 + j] = cs[j]
    for j in range(mem.shape[0]):
        out[Z_LAW0 + j] = gstate[mem[j]]


@numba.njit(_JAC_SIG, cache=True, nogil=True)
def closed_loop_jacobian(kernel, gstate, gparams, table, ctx, g, p, z, mem, u_d, s_ref, dt, n_sub,
                         settle, steps, jac):
    """Settle the law's memory at z (`settle` periods with the vessel and controller held at z),
    then the central-difference Jacobian of closed_loop_period there (column i with step
    steps[i]), every evaluation from the settled gstate. Updates z's memory entries and gstate;
    returns max |F(z) - z| at the settled point."""
    n = z.shape[0]
    n_mem = mem.shape[0]
    zp = np.empty(n)
    fp = np.empty(n)
    fm = np.empty(n)
    gs = np.empty_like(gstate)
    cx = np.empty_like(ctx)
    for _ in range(settle):
        cx[:] = ctx
        closed_loop_period(kernel, gstate, gparams, table, cx, g, p, z, mem, u_d, s_ref, dt, n_sub, fp)
        for j in range(n_mem):
            z[n - n_mem + j] = fp[n - n_mem + j]
    gs[:] = gstate
    cx[:] = ctx
    closed_loop_period(kernel, gs, gparams, table, cx, g, p, z, mem, u_d, s_ref, dt, n_sub, fp)
    residual = 0.0
    for k in range(n):
        residual = max(residual, abs(fp[k] - z[k]))
    for i in range(n):
        h = steps[i]
        for sign in (1.0, -1.0):
            zp[:] = z
            zp[i] = z[i] + sign * h
            gs[:] = gstate
            cx[:] = ctx
            closed_loop_period(kernel, gs, gparams, table, cx, g, p, zp, mem, u_d, s_ref, dt, n_sub,
                               fp if sign > 0.0 else fm)
        for k in range(n):
            jac[k, i] = (fp[k] - fm[k]) / (2.0 * h)
    return residual


@dataclass(frozen=True)
class ClosedLoopLinearisation:
    """The linearised closed loop at one speed (see the module docstring)."""

    speed_mps: float
    dt_s: float
    state_names: tuple[str, ...]
    equilibrium: np.ndarray
    equilibrium_residual: float   # max |F(z*) - z*| (0 up to round-off at a true equilibrium)
    jacobian: np.ndarray
    multipliers: np.ndarray       # discrete eigenvalues mu, by decreasing |mu|
    eigenvalues_1ps: np.ndarray   # ln(mu) / dt [1/s], same order (-inf for mu = 0)
    lateral_eigenvalues_1ps: np.ndarray  # the modes that move the vessel sideways (see lateral)
    asymmetry: float              # |M J M - J| / |J|: 0 for a port-starboard symmetric boat

    @property
    def spectral_abscissa_1ps(self) -> float:
        """Largest real part of the continuous-equivalent eigenvalues: < 0 iff stable; its
        magnitude is the decay rate of the slowest mode."""
        return float(np.max(self.eigenvalues_1ps.real))

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    @property
    def dominant_1ps(self) -> complex:
        """The eigenvalue with the largest real part (its pair is its conjugate)."""
        e = self.eigenvalues_1ps
        i = int(np.argmax(e.real + 1e-12 * np.abs(e.imag)))
        return complex(e[i])

    @property
    def lateral_spectral_abscissa_1ps(self) -> float:
        """Largest real part among the lateral modes (those of y, heading, sway, yaw, the
        propeller difference, the heading integral and the law's sideways memory): the decay rate
        of the cross-track error. The surge/speed modes of a symmetric boat never move it
        sideways (they are the mirror-symmetric half of the loop)."""
        return float(np.max(self.lateral_eigenvalues_1ps.real))

    def slowest(self, n: int = 4) -> np.ndarray:
        """The n eigenvalues with the largest real parts, largest first."""
        e = self.eigenvalues_1ps
        return e[np.argsort(-e.real, kind="stable")][:n]


# Parity of each base state under the port-starboard mirror (y, psi, v, r, the heading channel
# change sign; u and the speed channel do not; the propellers swap).
_BASE_PARITY = (-1, -1, 1, -1, -1, 0, 0, 1, -1, 1, -1)


def mirror_matrix(memory_parity: tuple[int, ...]) -> np.ndarray:
    """The port-starboard mirror M acting on z (M^2 = I)."""
    n = len(_BASE_PARITY) + len(memory_parity)
    m = np.zeros((n, n))
    for i, sign in enumerate(_BASE_PARITY + tuple(memory_parity)):
        m[i, i] = sign
    m[Z_N_LEFT, Z_N_RIGHT] = m[Z_N_RIGHT, Z_N_LEFT] = 1.0
    return m


def _continuous(mu: np.ndarray, dt_s: float) -> np.ndarray:
    lam = np.full(mu.shape, -np.inf, dtype=complex)
    nz = mu != 0.0
    lam[nz] = np.log(mu[nz].astype(complex)) / dt_s
    return lam


def calm(vessel: Any) -> Any:
    """The vessel without a constant disturbance (the general model's identified wind): straight
    motion is an equilibrium only in calm water, and a disturbance is the day's, not the boat's."""
    without = getattr(vessel, "without_disturbance", None)
    return without() if callable(without) else vessel


def _line_table() -> np.ndarray:
    from usv_salvage.guidance.laws import readonly_table
    from usv_salvage.paths import LinePath

    return readonly_table(LinePath((-_LINE_HALF_LENGTH_M, 0.0), (_LINE_HALF_LENGTH_M, 0.0)).table)


@dataclass(frozen=True)
class _Equilibrium:
    """Straight motion at one speed: what the Jacobian is taken about."""

    p: np.ndarray
    g: np.ndarray
    speed_mps: float
    u_d_mps: float
    n0_rps: float
    speed_integral: float
    table: np.ndarray
    s_ref_m: float


def straight_equilibrium(vessel: Any, gains: ControllerGains, speed_mps: float) -> _Equilibrium:
    if not (isinstance(speed_mps, int | float) and math.isfinite(speed_mps) and speed_mps > 0.0):
        raise ParameterError("speed_mps", speed_mps, "a finite speed > 0", "closed-loop linearisation")
    vessel = calm(vessel)
    p = np.ascontiguousarray(vessel.as_array(), dtype=np.float64)
    g = np.ascontiguousarray(gains.as_array(), dtype=np.float64)
    top = vessel.steady_speed_mps(vessel.n_max_rps)
    if speed_mps > top:
        raise ParameterError("speed_mps", speed_mps, f"a speed the vessel holds with both propellers at "
                             f"most n_max = {vessel.n_max_rps} r/s (top speed {top:.3f} m/s)",
                             "closed-loop linearisation")
    n0 = cruise_propeller_rps(vessel, float(speed_mps))
    # The speed PID holds n0 through its integral (n_v = 2 n0 = k_vi * integral); without
    # integral action it needs a standing speed error, so u_d sits above the speed.
    u_d = float(speed_mps)
    speed_integral = 0.0
    if g[G_KVI] > 0.0:
        speed_integral = 2.0 * n0 / g[G_KVI]
    elif g[G_KVP] > 0.0:
        u_d = float(speed_mps) + 2.0 * n0 / g[G_KVP]
    else:
        raise ParameterError("gains", gains, "a speed controller with k_vp > 0 or k_vi > 0",
                             "closed-loop linearisation")
    table = _line_table()
    return _Equilibrium(p, g, float(speed_mps), u_d, n0, speed_integral, table,
                        float(path_length(table)) / 2.0)


def closed_loop_jacobian_at(law: Any, eq: _Equilibrium, dt_s: float = 0.1,
                            plant_substep_s: float = DEFAULT_PLANT_SUBSTEP_S,
                            relative_step: float = 1e-6, settle_periods: int = 50
                            ) -> tuple[np.ndarray, np.ndarray, float]:
    """(Jacobian, equilibrium z, residual) of the closed loop with `law` at `eq`."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ParameterError("dt_s", dt_s, "a finite period > 0", "closed-loop linearisation")
    law.reset()
    mem = np.asarray(law.memory_slots, dtype=np.int64)
    kernel, gstate, gparams, ctx = law.kernel_args()
    n_sub = max(1, int(math.ceil(dt_s / plant_substep_s - 1e-9)))
    z = np.zeros(Z_LAW0 + mem.size)
    z[Z_U] = eq.speed_mps
    z[Z_N_LEFT] = z[Z_N_RIGHT] = eq.n0_rps
    z[Z_CS0] = eq.speed_integral
    z[Z_LAW0:] = gstate[mem] if mem.size else 0.0
    ctx[:] = K.default_ctx(eq.u_d_mps)
    # Steps scaled to each entry (the memory entries are scaled at their reset value).
    steps = relative_step * np.maximum(1.0, np.abs(z))
    jac = np.empty((z.size, z.size))
    residual = closed_loop_jacobian(kernel, gstate, gparams, eq.table, ctx, eq.g, eq.p, z, mem,
                                    eq.u_d_mps, eq.s_ref_m, float(dt_s), n_sub, int(settle_periods),
                                    steps, jac)
    law.reset()
    return jac, z, float(residual)


def linearise_closed_loop(law: Any, vessel: Any, gains: ControllerGains = TABLE1_GAINS,
                          speed_mps: float = 5.0, dt_s: float = 0.1,
                          plant_substep_s: float = DEFAULT_PLANT_SUBSTEP_S,
                          relative_step: float = 1e-6, settle_periods: int = 50
                          ) -> ClosedLoopLinearisation:
    """Linearise vessel + controller + `law` (a KernelGuidanceLaw) about straight motion at
    `speed_mps` and return the eigenvalues (see the module docstring).

    `vessel` is any vessel object (its ``as_array()`` is what the kernels take). The law's memory
    starts from its reset value and is settled by `settle_periods` periods at the equilibrium;
    the law itself is left reset. `relative_step` scales the central differences."""
    eq = straight_equilibrium(vessel, gains, speed_mps)
    jac, z, residual = closed_loop_jacobian_at(law, eq, dt_s, plant_substep_s, relative_step,
                                               settle_periods)
    mu = np.linalg.eigvals(jac)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    lam = _continuous(mu, dt_s)
    # A port-starboard symmetric loop commutes with the mirror M, so it splits into the
    # mirror-symmetric (surge) half and the antisymmetric (lateral) half: the lateral modes are
    # the eigenvalues of J on the -1 eigenspace of M.
    mirror = mirror_matrix(tuple(law.memory_parity))
    asym = float(np.abs(mirror @ jac @ mirror - jac).max() / max(np.abs(jac).max(), 1e-300))
    w, basis = np.linalg.eigh(mirror)
    b = basis[:, w < 0.0]
    mu_lat = np.linalg.eigvals(b.T @ jac @ b)
    lam_lat = _continuous(mu_lat[np.argsort(-np.abs(mu_lat), kind="stable")], dt_s)
    names = BASE_STATE_NAMES + tuple(law.memory_names)
    return ClosedLoopLinearisation(float(speed_mps), float(dt_s), names, z, float(residual), jac, mu, lam,
                                   lam_lat, asym)


def yaw_damping_1ps(vessel: Any, speed_mps: float) -> float:
    """d r' / d r of the vessel model on a straight run at `speed_mps` (model.vessel_derivative,
    central difference): the open-loop yaw damping rate, -1 / (yaw time constant)."""
    vessel = calm(vessel)
    p = np.ascontiguousarray(vessel.as_array(), dtype=np.float64)
    n0 = cruise_propeller_rps(vessel, float(speed_mps))
    h = 1e-6
    up = vessel_derivative(0.0, speed_mps, 0.0, h, n0, n0, p, 0.0, 0.0)[5]
    dn = vessel_derivative(0.0, speed_mps, 0.0, -h, n0, n0, p, 0.0, 0.0)[5]
    return float((up - dn) / (2.0 * h))

