"""Parameter validation: a bad value fails at construction with the field's name and value."""

from __future__ import annotations

import math

import pytest

from usv_salvage.errors import ParameterError
from usv_salvage.params import PAPER_EXPERIMENT, PAPER_SIM, ControllerGains, vessel_preset


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("m_u_kg", -1.0, "[0.1, "),
        ("prop_diameter_m", 0.0, "[0.001, "),
        ("k_t", math.nan, "finite"),
        ("n_max_rps", math.inf, "finite"),
        ("x_u_kgps", -0.1, ">= 0"),
        ("thrust_deduction", 1.5, "[0.0, 0.95]"),
        ("beam_m", "wide", "real number"),
    ],
)
def test_bad_vessel_value_names_field_and_value(field, value, expected):
    with pytest.raises(ParameterError) as info:
        PAPER_SIM.replace(**{field: value})
    msg = str(info.value)
    shown = repr(value if isinstance(value, str) else float(value))
    assert field in msg and expected in msg and shown in msg


def test_presets():
    assert vessel_preset("paper-sim") is PAPER_SIM
    assert PAPER_SIM.m_u_kg == 35.8 and PAPER_SIM.prop_half_spacing_m == 0.5
    assert PAPER_EXPERIMENT.length_m == 4.8 and PAPER_EXPERIMENT.k_t == 0.13
    with pytest.raises(ParameterError, match="preset"):
        vessel_preset("titanic")


def test_gains_validation_and_from_mapping():
    with pytest.raises(ParameterError, match="k_hp"):
        ControllerGains(k_vp=1, k_vi=0, k_vd=0, k_hp=-1, k_hi=0, k_hd=0)
    with pytest.raises(ParameterError, match="k_xx"):
        ControllerGains.from_mapping({"k_xx": 1.0})
    with pytest.raises(ParameterError, match="required"):
        ControllerGains.from_mapping({"k_vp": 1.0})
    with pytest.raises(ParameterError, match="six numbers"):
        ControllerGains.from_array([1, 2, 3])
