"""Closed-loop simulation: the loop, the world around the vessel, and the result object."""

from usv_salvage.sim.environment import Environment, SensorModel, TargetMotion
from usv_salvage.sim.result import SimResult
from usv_salvage.sim.simulator import ControlSystem, Observation, VesselPlant, simulate

__all__ = [
    "ControlSystem",
    "Environment",
    "Observation",
    "SensorModel",
    "SimResult",
    "TargetMotion",
    "VesselPlant",
    "simulate",
]
