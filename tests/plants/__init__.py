"""Independent test plants: boats simulated by code that shares nothing with the package's vessel
kernels and has a different structure from its general model (see `independent`). They exist
to test identification, tuning and the mission controller on plants nobody tuned on."""

from plants.independent import PLANT_SPECS, HullSpec, IndependentPlant, make_plant, trial_log

__all__ = ["PLANT_SPECS", "HullSpec", "IndependentPlant", "make_plant", "trial_log"]
