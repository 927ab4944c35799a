"""Shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from usv_salvage.params import PAPER_SIM


@pytest.fixture
def p() -> np.ndarray:
    return PAPER_SIM.as_array()
