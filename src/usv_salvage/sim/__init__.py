"""Closed-loop simulation: the loop, the plant interface, the world around the vessel, and the
result object."""

from usv_salvage.sim.environment import Environment, SensorModel, TargetMotion
from usv_salvage.sim.plant import Plant, VesselPlant, check_plant, load_plant
from usv_salvage.sim.result import SimResult
from usv_salvage.sim.simulator import ControlSystem, Observation, simulate

__all__ = [
    "ControlSystem",
    "Environment",
    "Observation",
    "Plant",
    "SensorModel",
    "SimResult",
    "TargetMotion",
    "VesselPlant",
    "check_plant",
    "load_plant",
    "simulate",
]
