"""Vessel parameter sets: the paper's printed model and the general Fossen 3-DOF model.

Both are frozen, validated dataclasses with units in their names and the same interface
(`Vessel`): hull size and propeller limits as attributes, `as_array()` packing everything for
the compiled kernels (`vessels.layout`), `to_dict()` / `vessel_from_mapping()` for TOML files.
Every consumer takes a `Vessel`; nothing outside `vessels/` reads a model's own field names.
Damping terms are magnitudes (they remove energy); masses include added mass.

Plausibility bounds (a value outside is an error that names the field): length 0.2-400 m, beam
0.05 m up to the length, propeller lever arm up to the beam, masses 0.1 kg-1e7 kg (inertias
1e-3-1e10 kg m^2), propeller speed limit up to 1000 r/s and rate limit up to 1e4 r/s^2,
thrust deduction 0-0.95, propeller lag up to 10 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from usv_salvage.errors import ParameterError
from usv_salvage.validation import Validated, check_range, finite, nonnegative, positive, ranged
from usv_salvage.vessels import layout as L


class Vessel(Validated):
    """What every vessel model provides (the one interface every consumer uses)."""

    kind: ClassVar[str] = ""
    name: str
    length_m: float
    beam_m: float
    prop_half_spacing_m: float
    n_max_rps: float
    ndot_max_rps2: float

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.beam_m > self.length_m:
            raise ParameterError("beam_m", self.beam_m, f"<= length_m = {self.length_m}", self._where)
        if self.prop_half_spacing_m > self.beam_m:
            raise ParameterError("prop_half_spacing_m", self.prop_half_spacing_m,
                                 f"<= beam_m = {self.beam_m} (the propellers' lever arm)", self._where)
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", self.name, "a non-empty string", self._where)

    def as_array(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def thrust_ahead_ns2(self) -> float:
        """Ahead thrust coefficient of one propeller, F = k n|n| [N/(r/s)^2]."""
        return float(self.as_array()[L.P_THRUST])

    def max_thrust_accel_mps2(self) -> float:
        """Acceleration from both propellers at +n_max, drag ignored."""
        p = self.as_array()
        thrust = (1.0 - p[L.P_T_P]) * 2.0 * p[L.P_THRUST] * self.n_max_rps**2
        return float(thrust / p[L.P_M_U])

    def steady_speed_mps(self, n_rps: float) -> float:
        """Surge speed through the water where thrust equals drag, both propellers at n (a
        straight run, no disturbance in sway and yaw)."""
        from scipy.optimize import brentq

        from usv_salvage.vessels.dynamics import surge_force_n

        p = self.as_array()
        if surge_force_n(0.0, n_rps, n_rps, p) == 0.0:
            return 0.0
        hi = 1.0
        sign = 1.0 if surge_force_n(0.0, n_rps, n_rps, p) > 0.0 else -1.0
        while sign * surge_force_n(sign * hi, n_rps, n_rps, p) > 0.0:
            hi *= 2.0
            if hi > 1e4:
                raise ParameterError("n_rps", n_rps, "a propeller speed with a finite steady speed "
                                     "(the vessel has no surge damping)", self._where)
        lo_u, hi_u = (0.0, hi) if sign > 0 else (-hi, 0.0)
        return float(brentq(lambda u: surge_force_n(u, n_rps, n_rps, p), lo_u, hi_u, xtol=1e-12))


@dataclass(frozen=True)
class VesselParams(Vessel):
    """The paper's printed model (section 2.2, eqs. 2-7; Table 2; section 4.1)."""

    kind: ClassVar[str] = "printed"
    _where: ClassVar[str] = "vessel"

    m_u_kg: float = ranged(0.1, 1e7)
    m_v_kg: float = ranged(0.1, 1e7)
    m_r_kgm2: float = ranged(1e-3, 1e10)
    x_u_kgps: float = nonnegative()
    y_v_kgps: float = nonnegative()
    n_r_kgm2ps: float = nonnegative()
    length_m: float = ranged(0.2, 400.0)
    beam_m: float = ranged(0.05, 100.0)
    prop_half_spacing_m: float = ranged(1e-3, 100.0)
    thrust_deduction: float = ranged(0.0, 0.95)
    yaw_moment_coeff: float = nonnegative()
    n_max_rps: float = ranged(1e-3, 1000.0)
    ndot_max_rps2: float = ranged(1e-3, 1e4)
    prop_diameter_m: float = ranged(1e-3, 10.0)
    k_t: float = ranged(1e-4, 10.0)
    rho_kgpm3: float = ranged(500.0, 1500.0, default=1000.0)
    name: str = field(default="custom")

    @property
    def thrust_coeff_ns2(self) -> float:
        """F = thrust_coeff * n |n| (eq. 29): rho D^4 K_T."""
        return self.rho_kgpm3 * self.prop_diameter_m**4 * self.k_t

    def as_array(self) -> np.ndarray:
        p = np.zeros(L.N_VESSEL_SLOTS)
        p[L.P_M_U] = self.m_u_kg
        p[L.P_M_V] = self.m_v_kg
        p[L.P_M_R] = self.m_r_kgm2
        p[L.P_X_U] = self.x_u_kgps
        p[L.P_Y_V] = self.y_v_kgps
        p[L.P_N_R] = self.n_r_kgm2ps
        p[L.P_T_P] = self.thrust_deduction
        p[L.P_B_P] = self.yaw_moment_coeff
        p[L.P_D0] = self.prop_half_spacing_m
        p[L.P_THRUST] = self.thrust_coeff_ns2
        p[L.P_K_ASTERN] = self.thrust_coeff_ns2
        p[L.P_N_MAX] = self.n_max_rps
        p[L.P_NDOT_MAX] = self.ndot_max_rps2
        p[L.P_KIND] = L.KIND_PRINTED
        return p

    def steady_speed_mps(self, n_rps: float) -> float:
        """Closed form for the printed model (linear surge damping)."""
        thrust = (1.0 - self.thrust_deduction) * 2.0 * self.thrust_coeff_ns2 * n_rps * abs(n_rps)
        if self.x_u_kgps == 0.0:
            raise ParameterError("x_u_kgps", 0.0, "> 0 for a finite steady speed", self._where)
        return thrust / self.x_u_kgps


@dataclass(frozen=True)
class GeneralVesselParams(Vessel):
    """Fossen's 3-DOF manoeuvring model of a twin-propeller, no-rudder boat.

    M = [[m_u, 0, 0], [0, m_v, m_vr], [0, m_vr, m_r]] (rigid body plus added mass; m_vr =
    m x_g - Y_rdot), C(nu) derived from M, damping D(nu) nu = [X_u u + X_uu |u|u,
    Y_v v + Y_r r + Y_vv |v|v, N_v v + N_r r + N_rr |r|r]; thrust F = k n|n| with separate ahead
    and astern coefficients per propeller; surge force (1 - t_p)(F_l + F_r), yaw moment
    d0 (F_r - F_l); a first-order propeller lag on top of the rate limit; an optional constant
    body-frame disturbance (tau_x, tau_y, tau_n), e.g. a steady wind.
    """

    kind: ClassVar[str] = "general"
    _where: ClassVar[str] = "vessel"

    m_u_kg: float = ranged(0.1, 1e7)
    m_v_kg: float = ranged(0.1, 1e7)
    m_r_kgm2: float = ranged(1e-3, 1e10)
    length_m: float = ranged(0.2, 400.0)
    beam_m: float = ranged(0.05, 100.0)
    prop_half_spacing_m: float = ranged(1e-3, 100.0)
    n_max_rps: float = ranged(1e-3, 1000.0)
    ndot_max_rps2: float = ranged(1e-3, 1e4)
    k_ahead_ns2: float = positive()
    k_astern_ns2: float = positive()
    x_u_kgps: float = nonnegative(default=0.0)
    x_uu_kgpm: float = nonnegative(default=0.0)
    y_v_kgps: float = nonnegative(default=0.0)
    y_vv_kgpm: float = nonnegative(default=0.0)
    n_r_kgm2ps: float = nonnegative(default=0.0)
    n_rr_kgm2: float = nonnegative(default=0.0)
    m_vr_kgm: float = finite(default=0.0)
    y_r_kgmps: float = finite(default=0.0)
    n_v_kgmps: float = finite(default=0.0)
    thrust_deduction: float = ranged(0.0, 0.95, default=0.0)
    prop_lag_s: float = ranged(0.0, 10.0, default=0.0)
    disturbance_x_n: float = finite(default=0.0)
    disturbance_y_n: float = finite(default=0.0)
    disturbance_n_nm: float = finite(default=0.0)
    name: str = field(default="custom")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.m_vr_kgm**2 >= self.m_v_kg * self.m_r_kgm2:
            raise ParameterError("m_vr_kgm", self.m_vr_kgm,
                                 f"|m_vr| < sqrt(m_v m_r) = {math.sqrt(self.m_v_kg * self.m_r_kgm2):.4g} "
                                 "(a positive definite mass matrix)", self._where)
        if self.x_u_kgps == 0.0 and self.x_uu_kgpm == 0.0:
            raise ParameterError("x_u_kgps", 0.0, "> 0, or x_uu_kgpm > 0 (some surge damping)", self._where)
        check_range(self._where, "k_astern_ns2", self.k_astern_ns2, 0.0, 10.0 * self.k_ahead_ns2)

    def as_array(self) -> np.ndarray:
        p = np.zeros(L.N_VESSEL_SLOTS)
        p[L.P_KIND] = L.KIND_GENERAL
        p[L.P_M_U] = self.m_u_kg
        p[L.P_M_V] = self.m_v_kg
        p[L.P_M_R] = self.m_r_kgm2
        p[L.P_M_VR] = self.m_vr_kgm
        p[L.P_X_U] = self.x_u_kgps
        p[L.P_X_UU] = self.x_uu_kgpm
        p[L.P_Y_V] = self.y_v_kgps
        p[L.P_Y_VV] = self.y_vv_kgpm
        p[L.P_Y_R] = self.y_r_kgmps
        p[L.P_N_V] = self.n_v_kgmps
        p[L.P_N_R] = self.n_r_kgm2ps
        p[L.P_N_RR] = self.n_rr_kgm2
        p[L.P_T_P] = self.thrust_deduction
        p[L.P_B_P] = 0.0
        p[L.P_D0] = self.prop_half_spacing_m
        p[L.P_THRUST] = self.k_ahead_ns2
        p[L.P_K_ASTERN] = self.k_astern_ns2
        p[L.P_LAG_S] = self.prop_lag_s
        p[L.P_N_MAX] = self.n_max_rps
        p[L.P_NDOT_MAX] = self.ndot_max_rps2
        p[L.P_TAU_X] = self.disturbance_x_n
        p[L.P_TAU_Y] = self.disturbance_y_n
        p[L.P_TAU_N] = self.disturbance_n_nm
        return p

    def without_disturbance(self) -> GeneralVesselParams:
        return self.replace(disturbance_x_n=0.0, disturbance_y_n=0.0, disturbance_n_nm=0.0)


VESSEL_KINDS: dict[str, type[Vessel]] = {"printed": VesselParams, "general": GeneralVesselParams}


def vessel_to_dict(vessel: Vessel) -> dict[str, Any]:
    """A TOML-able mapping that `vessel_from_mapping` turns back into the same vessel."""
    d = {"model": vessel.kind}
    d.update(vessel.to_dict())
    return d


def vessel_from_mapping(data: dict[str, Any], where: str = "vessel") -> Vessel:
    """Build a vessel from a mapping: `model` = "printed" (default) or "general", then the
    fields of that model (unknown and missing fields are errors naming the field)."""
    data = dict(data)
    kind = data.pop("model", "printed")
    cls = VESSEL_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ParameterError("model", kind, f"one of {sorted(VESSEL_KINDS)}", where)
    return cls.from_mapping(data, where)
