"""Typed, validated parameters with units in their names.

A bad value fails here, at construction, with the field's name and the offending value, never
later as a NaN in a simulation. Each parameter set packs itself into a flat float64 array for the
compiled kernels (`as_array`), with the index constants below naming the slots.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from usv_salvage.errors import ParameterError

# Slots of the vessel parameter array consumed by the model kernels.
P_M_U, P_M_V, P_M_R, P_X_U, P_Y_V, P_N_R, P_T_P, P_B_P, P_D0, P_THRUST, P_N_MAX, P_NDOT_MAX = range(
    12
)
N_VESSEL_SLOTS = 12

# Slots of the controller gain array (eq. 25 order).
G_KVP, G_KVI, G_KVD, G_KHP, G_KHI, G_KHD = range(6)
GAIN_NAMES = ("k_vp", "k_vi", "k_vd", "k_hp", "k_hi", "k_hd")


def _check_finite(where: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(name, value, "a real number", where)
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, value, "a finite number", where)
    return value


def check_positive(where: str, name: str, value: Any) -> float:
    value = _check_finite(where, name, value)
    if value <= 0.0:
        raise ParameterError(name, value, "a number > 0", where)
    return value


def check_nonnegative(where: str, name: str, value: Any) -> float:
    value = _check_finite(where, name, value)
    if value < 0.0:
        raise ParameterError(name, value, "a number >= 0", where)
    return value


def check_finite(where: str, name: str, value: Any) -> float:
    return _check_finite(where, name, value)


def check_range(where: str, name: str, value: Any, lo: float, hi: float) -> float:
    value = _check_finite(where, name, value)
    if not lo <= value <= hi:
        raise ParameterError(name, value, f"a number in [{lo}, {hi}]", where)
    return value


class _Validated:
    """Mixin: dataclass fields carry a `check` in their metadata, run in __post_init__."""

    _where: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(self._where, f.name, getattr(self, f.name)))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = ""):
        """Build from a plain mapping; unknown and missing keys are errors, not silent defaults."""
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], f"one of {sorted(names)}", where or cls._where)
        required = {
            f.name
            for f in fields(cls)  # type: ignore[arg-type]
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        }
        missing = sorted(required - set(data))
        if missing:
            raise ParameterError(missing[0], None, "a value (the field is required)", where or cls._where)
        return cls(**dict(data))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def replace(self, **changes: Any):
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


def _pos(**kw: Any) -> Any:
    return field(metadata={"check": check_positive}, **kw)


def _nonneg(**kw: Any) -> Any:
    return field(metadata={"check": check_nonnegative}, **kw)


def _frac(**kw: Any) -> Any:
    return field(metadata={"check": lambda w, n, v: check_range(w, n, v, 0.0, 0.95)}, **kw)


@dataclass(frozen=True)
class VesselParams(_Validated):
    """Twin-propeller, no-rudder USV (section 2.2, eqs. 2-7; Table 2; section 4.1).

    Masses include added mass (m_u = m - X_udot ...). Damping terms are magnitudes (they remove
    energy). `prop_half_spacing_m` is d0 = gamma, the distance of each propeller from the
    centre line.
    """

    _where: ClassVar[str] = "vessel"

    m_u_kg: float = _pos()
    m_v_kg: float = _pos()
    m_r_kgm2: float = _pos()
    x_u_kgps: float = _nonneg()
    y_v_kgps: float = _nonneg()
    n_r_kgm2ps: float = _nonneg()
    length_m: float = _pos()
    beam_m: float = _pos()
    prop_half_spacing_m: float = _pos()
    thrust_deduction: float = _frac()
    yaw_moment_coeff: float = _nonneg()
    n_max_rps: float = _pos()
    ndot_max_rps2: float = _pos()
    prop_diameter_m: float = _pos()
    k_t: float = _pos()
    rho_kgpm3: float = _pos(default=1000.0)
    name: str = field(default="custom")

    @property
    def thrust_coeff_ns2(self) -> float:
        """F = thrust_coeff * n |n| (eq. 29): rho D^4 K_T."""
        return self.rho_kgpm3 * self.prop_diameter_m**4 * self.k_t

    def as_array(self) -> np.ndarray:
        p = np.empty(N_VESSEL_SLOTS)
        p[P_M_U] = self.m_u_kg
        p[P_M_V] = self.m_v_kg
        p[P_M_R] = self.m_r_kgm2
        p[P_X_U] = self.x_u_kgps
        p[P_Y_V] = self.y_v_kgps
        p[P_N_R] = self.n_r_kgm2ps
        p[P_T_P] = self.thrust_deduction
        p[P_B_P] = self.yaw_moment_coeff
        p[P_D0] = self.prop_half_spacing_m
        p[P_THRUST] = self.thrust_coeff_ns2
        p[P_N_MAX] = self.n_max_rps
        p[P_NDOT_MAX] = self.ndot_max_rps2
        return p

    def steady_speed_mps(self, n_rps: float) -> float:
        """Surge speed where thrust equals drag for equal propeller speeds n (straight run)."""
        thrust = (1.0 - self.thrust_deduction) * 2.0 * self.thrust_coeff_ns2 * n_rps * abs(n_rps)
        if self.x_u_kgps == 0.0:
            raise ParameterError("x_u_kgps", 0.0, "> 0 for a finite steady speed", self._where)
        return thrust / self.x_u_kgps


# Table 2 and section 4.1 of the paper: the simulated, scaled-down USV.
PAPER_SIM = VesselParams(
    name="paper-sim",
    m_u_kg=35.800,
    m_v_kg=47.049,
    m_r_kgm2=2.676,
    x_u_kgps=0.422,
    y_v_kgps=1.600,
    n_r_kgm2ps=2.220,
    length_m=6.0,
    beam_m=1.5,
    prop_half_spacing_m=0.5,
    thrust_deduction=0.40,
    yaw_moment_coeff=0.30,
    n_max_rps=15.0,
    ndot_max_rps2=5.0,
    prop_diameter_m=0.10,
    k_t=0.32,
)


def _paper_experiment() -> VesselParams:
    """Table 5 boat. The paper gives no hydrodynamic coefficients for it; they are estimated.

    Estimation (documented rules of thumb, not measurements):
    - m_u = m (550 kg) x 1.05 (5% surge added mass); m_v = m_u x (47.049 / 35.800): the
      simulated boat's sway/surge mass ratio is kept so that the printed u*r yaw coupling keeps
      its sign and relative size.
    - m_r = 1.2 x I_z with I_z = m (L^2 + b^2) / 12 (a box hull) plus 20% added inertia.
    - X_u from a top speed of 3.0 m/s at full thrust (a typical small rescue USV); Y_v = X_u x
      (1.600 / 0.422), the simulated boat's sway/surge damping ratio; N_r from a turn rate of
      0.35 rad/s in place at full differential thrust.
    - The propeller rate limit (not in Table 5) is Table 2's 5 r/s^2; thrust deduction 0.40 as
      Table 2 (not in Table 5).
    """
    mass = 550.0
    m_u = mass * 1.05
    m_v = m_u * (47.049 / 35.800)
    m_r = 1.2 * mass * (4.80**2 + 1.60**2) / 12.0
    n_max, d0, t_p, b_p = 13.33, 0.65, 0.40, 0.29
    f_max = 1000.0 * 0.15**4 * 0.13 * n_max**2
    x_u = (1.0 - t_p) * 2.0 * f_max / 3.0
    n_r = (1.0 + b_p) * d0 * 2.0 * f_max / 0.35
    return VesselParams(
        name="paper-experiment",
        m_u_kg=m_u,
        m_v_kg=m_v,
        m_r_kgm2=m_r,
        x_u_kgps=x_u,
        y_v_kgps=x_u * 1.600 / 0.422,
        n_r_kgm2ps=n_r,
        length_m=4.80,
        beam_m=1.60,
        prop_half_spacing_m=d0,
        thrust_deduction=t_p,
        yaw_moment_coeff=b_p,
        n_max_rps=n_max,
        ndot_max_rps2=5.0,
        prop_diameter_m=0.15,
        k_t=0.13,
    )


PAPER_EXPERIMENT = _paper_experiment()

VESSEL_PRESETS: dict[str, VesselParams] = {p.name: p for p in (PAPER_SIM, PAPER_EXPERIMENT)}


def vessel_preset(name: str) -> VesselParams:
    try:
        return VESSEL_PRESETS[name]
    except KeyError:
        raise ParameterError("preset", name, f"one of {sorted(VESSEL_PRESETS)}", "vessel") from None


@dataclass(frozen=True)
class ControllerGains(_Validated):
    """PID gains of the heading and speed controller (eqs. 21-22, Table 1)."""

    _where: ClassVar[str] = "controller.gains"

    k_vp: float = _nonneg()
    k_vi: float = _nonneg()
    k_vd: float = _nonneg()
    k_hp: float = _nonneg()
    k_hi: float = _nonneg()
    k_hd: float = _nonneg()

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in GAIN_NAMES], dtype=np.float64)

    @classmethod
    def from_array(cls, values: Any) -> ControllerGains:
        values = np.asarray(values, dtype=float).ravel()
        if values.shape != (6,):
            raise ParameterError("gains", values.tolist(), "six numbers in eq. 25 order", cls._where)
        return cls(**dict(zip(GAIN_NAMES, values.tolist(), strict=True)))


TABLE1_GAINS = ControllerGains(k_vp=9.00, k_vi=0.08, k_vd=0.70, k_hp=5.00, k_hi=0.01, k_hd=1.00)
