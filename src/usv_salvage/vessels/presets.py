"""Vessel presets: the paper's boats, a sensitivity variant, and a small published boat.

- `paper-sim`: Table 2 and section 4.1 of the paper (the printed model, as printed).
- `paper-experiment`: the Table 5 boat; the paper gives no hydrodynamic coefficients for it, so
  they are estimated from stated rules of thumb (docs/decisions.md, "paper-experiment").
- `paper-sim-yv16`: a clearly labelled SENSITIVITY VARIANT of paper-sim with sway damping
  Y_v = 16 instead of 1.6, the one single-value reading of the printed parameters that keeps the
  physics and brings plain LOS close to the paper's Tables 3-4; `reproduce` stays on paper-sim.
- `small-boat`: a 2.0 m, 80 kg twin-thruster catamaran, the Maritime Robotics Otter as published
  in Fossen's MSS toolbox (`VESSELS/models/otter.m`, 2024 calibration) and Fossen (2021),
  Handbook of Marine Craft Hydrodynamics and Motion Control, in the general model (how each
  coefficient is derived: docs/decisions.md, "small-boat").
"""

from __future__ import annotations

import math

from usv_salvage.errors import ParameterError
from usv_salvage.vessels.models import GeneralVesselParams, Vessel, VesselParams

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
    """Table 5 boat with estimated hydrodynamics (docs/decisions.md, "paper-experiment")."""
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

PAPER_SIM_YV16 = PAPER_SIM.replace(name="paper-sim-yv16", y_v_kgps=16.0)


def _small_boat() -> GeneralVesselParams:
    """The Otter (MSS otter.m with its default 25 kg payload), reduced to 3 DOF."""
    g, rho_mss, length = 9.81, 1025.0, 2.0
    hull, payload = 55.0, 25.0
    mass = hull + payload
    x_g = hull * 0.2 / mass                      # hull CG 0.2 m forward, payload at the origin
    iz_hull = hull * (0.25 * length) ** 2 + hull * x_g**2   # R66 = 0.25 L, moved to the origin
    iz = iz_hull + mass * x_g**2                 # rigid-body yaw inertia about the origin
    a11 = 2.7 * rho_mss * (hull / rho_mss) ** (5.0 / 3.0) / length**2   # Soding (1982)
    m_u = mass + a11
    m_v = mass + 1.5 * hull                      # Yvdot = -1.5 m
    m_r = iz + 1.7 * iz_hull                     # Nrdot = -1.7 Iz
    u_max = 6.0 * 0.5144                         # 6 knots
    thrust_max_n = 24.4 * g                      # both propellers, ahead
    k_pos = 0.02216 / 2.0 * (2.0 * math.pi) ** 2  # N/(rad/s)^2 -> N/(r/s)^2, one propeller
    k_neg = 0.01289 / 2.0 * (2.0 * math.pi) ** 2
    n_max = math.sqrt(0.5 * thrust_max_n / k_pos)
    draft = (mass / rho_mss) / (2.0 * 0.4 * 0.25 * length)   # two pontoons, Cb 0.4, 0.25 m beam
    cross_flow = 0.5 * 1026.0 * draft * 1.0      # 0.5 rho T Cd_2D (Hoerner, B/2T ~ 0.64)
    return GeneralVesselParams(
        name="small-boat",
        m_u_kg=m_u,
        m_v_kg=m_v,
        m_r_kgm2=m_r,
        m_vr_kgm=mass * x_g,
        length_m=length,
        beam_m=1.08,
        prop_half_spacing_m=0.395,
        n_max_rps=n_max,
        ndot_max_rps2=n_max,                     # not published: full ahead from rest in 1 s
        k_ahead_ns2=k_pos,
        k_astern_ns2=k_neg,
        x_u_kgps=thrust_max_n / u_max,
        y_v_kgps=m_v / 1.0,                      # T_sway = 1 s
        y_vv_kgpm=cross_flow * length,
        n_r_kgm2ps=m_r / 1.0,                    # T_yaw = 1 s
        n_rr_kgm2=10.0 * m_r / 1.0 + cross_flow * length**4 / 32.0,
        prop_lag_s=0.1,
    )


SMALL_BOAT = _small_boat()

VESSEL_PRESETS: dict[str, Vessel] = {
    v.name: v for v in (PAPER_SIM, PAPER_EXPERIMENT, PAPER_SIM_YV16, SMALL_BOAT)
}


def vessel_preset(name: str) -> Vessel:
    try:
        return VESSEL_PRESETS[name]
    except (KeyError, TypeError):
        raise ParameterError("preset", name, f"one of {sorted(VESSEL_PRESETS)}", "vessel") from None
