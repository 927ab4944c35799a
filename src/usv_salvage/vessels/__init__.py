"""Vessel models behind one interface: parameter sets, the compiled dynamics, presets, and what
a boat can do (capabilities).

    from usv_salvage.vessels import SMALL_BOAT, capabilities, vessel_preset
    p = SMALL_BOAT.as_array()            # the packed vector every kernel takes
    caps = capabilities(SMALL_BOAT)      # top speed, stopping distance, spin rate, turn radius
"""

from usv_salvage.vessels.capabilities import Capabilities, capabilities, cruise_propeller_rps
from usv_salvage.vessels.layout import N_VESSEL_SLOTS
from usv_salvage.vessels.models import (
    VESSEL_KINDS,
    GeneralVesselParams,
    Vessel,
    VesselParams,
    vessel_from_mapping,
    vessel_to_dict,
)
from usv_salvage.vessels.presets import (
    PAPER_EXPERIMENT,
    PAPER_SIM,
    PAPER_SIM_YV16,
    SMALL_BOAT,
    VESSEL_PRESETS,
    vessel_preset,
)

__all__ = [
    "N_VESSEL_SLOTS",
    "PAPER_EXPERIMENT",
    "PAPER_SIM",
    "PAPER_SIM_YV16",
    "SMALL_BOAT",
    "VESSEL_KINDS",
    "VESSEL_PRESETS",
    "Capabilities",
    "GeneralVesselParams",
    "Vessel",
    "VesselParams",
    "capabilities",
    "cruise_propeller_rps",
    "vessel_from_mapping",
    "vessel_preset",
    "vessel_to_dict",
]
