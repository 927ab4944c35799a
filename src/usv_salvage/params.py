"""Typed, validated parameters with units in their names: controller gains here; the vessel
models and presets live in `usv_salvage.vessels` and are re-exported for convenience.

A bad value fails at construction with the field's name and the offending value, never later as
a NaN. Each parameter set packs itself into a flat float64 array for the compiled kernels
(`as_array`), with index constants naming the slots.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from usv_salvage.errors import ParameterError
from usv_salvage.validation import (
    Validated,
    _check_finite,
    check_finite,
    check_nonnegative,
    check_positive,
    check_range,
    nonnegative,
)
from usv_salvage.vessels.layout import (
    N_VESSEL_SLOTS,
    P_B_P,
    P_D0,
    P_K_ASTERN,
    P_KIND,
    P_LAG_S,
    P_M_R,
    P_M_U,
    P_M_V,
    P_N_MAX,
    P_N_R,
    P_NDOT_MAX,
    P_T_P,
    P_THRUST,
    P_X_U,
    P_Y_V,
)
from usv_salvage.vessels.models import GeneralVesselParams, Vessel, VesselParams
from usv_salvage.vessels.presets import (
    PAPER_EXPERIMENT,
    PAPER_SIM,
    PAPER_SIM_YV16,
    SMALL_BOAT,
    VESSEL_PRESETS,
    vessel_preset,
)

_Validated = Validated  # the name the package's parameter classes use

# Slots of the controller gain array (eq. 25 order).
G_KVP, G_KVI, G_KVD, G_KHP, G_KHI, G_KHD = range(6)
GAIN_NAMES = ("k_vp", "k_vi", "k_vd", "k_hp", "k_hi", "k_hd")


@dataclass(frozen=True)
class ControllerGains(Validated):
    """PID gains of the heading and speed controller (eqs. 21-22, Table 1)."""

    _where: ClassVar[str] = "controller.gains"

    k_vp: float = nonnegative()
    k_vi: float = nonnegative()
    k_vd: float = nonnegative()
    k_hp: float = nonnegative()
    k_hi: float = nonnegative()
    k_hd: float = nonnegative()

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in GAIN_NAMES], dtype=np.float64)

    @classmethod
    def from_array(cls, values: Any) -> ControllerGains:
        values = np.asarray(values, dtype=float).ravel()
        if values.shape != (6,):
            raise ParameterError("gains", values.tolist(), "six numbers in eq. 25 order", cls._where)
        return cls(**dict(zip(GAIN_NAMES, values.tolist(), strict=True)))


TABLE1_GAINS = ControllerGains(k_vp=9.00, k_vi=0.08, k_vd=0.70, k_hp=5.00, k_hi=0.01, k_hd=1.00)

__all__ = [
    "GAIN_NAMES",
    "N_VESSEL_SLOTS",
    "PAPER_EXPERIMENT",
    "PAPER_SIM",
    "PAPER_SIM_YV16",
    "P_B_P",
    "P_D0",
    "P_KIND",
    "P_K_ASTERN",
    "P_LAG_S",
    "P_M_R",
    "P_M_U",
    "P_M_V",
    "P_NDOT_MAX",
    "P_N_MAX",
    "P_N_R",
    "P_THRUST",
    "P_T_P",
    "P_X_U",
    "P_Y_V",
    "SMALL_BOAT",
    "TABLE1_GAINS",
    "VESSEL_PRESETS",
    "ControllerGains",
    "GeneralVesselParams",
    "Vessel",
    "VesselParams",
    "_check_finite",
    "check_finite",
    "check_nonnegative",
    "check_positive",
    "check_range",
    "vessel_preset",
]
