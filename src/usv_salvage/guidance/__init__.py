"""Path-following guidance: LOS, ILOS, AECLOS (reconstruction), ALOS, the paper's PLOS and
plos-adaptive (ours: PLOS's prediction on every stretch, designed from the boat's own model).

`make_guidance(name, vessel, gains, **overrides)` builds a law with the fairly tuned defaults of
`data/guidance_defaults.toml`; `PathFollowingSystem` runs a law with the heading/speed
controller as a closed-loop system for `sim.simulate`; `linearise_closed_loop` gives the
eigenvalues of the loop about straight motion.
"""

from __future__ import annotations

from typing import Any

from usv_salvage.errors import ParameterError
from usv_salvage.guidance.base import GuidanceLaw, GuidanceOutput
from usv_salvage.guidance.defaults import law_defaults
from usv_salvage.guidance.follower import PathFollowingSystem
from usv_salvage.guidance.laws import (
    LAW_CLASSES,
    MODEL_LAWS,
    PARAM_CLASSES,
    AeclosLaw,
    AeclosParams,
    AlosLaw,
    AlosParams,
    IlosLaw,
    IlosParams,
    KernelGuidanceLaw,
    LosLaw,
    LosParams,
    PlosAdaptiveLaw,
    PlosAdaptiveParams,
    PlosLaw,
    PlosParams,
)
from usv_salvage.guidance.linearise import ClosedLoopLinearisation, linearise_closed_loop
from usv_salvage.params import TABLE1_GAINS, ControllerGains, VesselParams

# The paper's comparison (Tables 3-4, `reproduce`) and every law the package offers.
PAPER_LAW_NAMES = ("los", "ilos", "aeclos", "alos", "plos")
LAW_NAMES = (*PAPER_LAW_NAMES, "plos-adaptive")
LAW_LABELS = {"los": "LOS", "ilos": "ILOS", "aeclos": "AECLOS (reconstruction)", "alos": "ALOS",
              "plos": "PLOS", "plos-adaptive": "PLOS-adaptive (ours)"}


def check_law_name(name: Any, where: str = "guidance") -> str:
    if not isinstance(name, str) or name not in LAW_NAMES:
        raise ParameterError("law", name, f"one of {', '.join(LAW_NAMES)}", where)
    return name


def law_parameters(name: str, defaults: dict[str, Any] | None = None, **overrides: Any):
    """The parameter object of law `name`: shipped defaults (or `defaults`, a parsed defaults
    file), then `overrides`. An unknown override is an error naming the known fields."""
    name = check_law_name(name)
    cls = PARAM_CLASSES[name]
    known = cls.field_names()
    for key, value in overrides.items():
        if key not in known:
            raise ParameterError(key, value, f"a parameter of {name}: one of {', '.join(known)}",
                                 f"guidance.{name}")
    values = law_defaults(name, defaults)
    values.update(overrides)
    return cls.from_mapping(values, where=f"guidance.{name}")


def make_guidance(name: str, vessel: VesselParams, gains: ControllerGains = TABLE1_GAINS,
                  defaults: dict[str, Any] | None = None, **overrides: Any) -> KernelGuidanceLaw:
    """A guidance law by name with the fairly tuned defaults; keyword overrides replace them."""
    params = law_parameters(name, defaults, **overrides)
    return build_law(name, params, vessel, gains)


def build_law(name: str, params: Any, vessel: VesselParams, gains: ControllerGains = TABLE1_GAINS
              ) -> KernelGuidanceLaw:
    """The law object from its parameter object (the model-predictive laws also take the vessel
    and the controller gains)."""
    if name in MODEL_LAWS:
        return LAW_CLASSES[name](params, vessel, gains)  # type: ignore[call-arg]
    return LAW_CLASSES[name](params)  # type: ignore[call-arg]


__all__ = [
    "LAW_CLASSES",
    "LAW_LABELS",
    "LAW_NAMES",
    "MODEL_LAWS",
    "PAPER_LAW_NAMES",
    "PARAM_CLASSES",
    "AeclosLaw",
    "AeclosParams",
    "AlosLaw",
    "AlosParams",
    "ClosedLoopLinearisation",
    "GuidanceLaw",
    "GuidanceOutput",
    "IlosLaw",
    "IlosParams",
    "KernelGuidanceLaw",
    "LosLaw",
    "LosParams",
    "PathFollowingSystem",
    "PlosAdaptiveLaw",
    "PlosAdaptiveParams",
    "PlosLaw",
    "PlosParams",
    "build_law",
    "check_law_name",
    "law_parameters",
    "linearise_closed_loop",
    "make_guidance",
]
