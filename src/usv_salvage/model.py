"""The vessel model kernels (re-exported from `usv_salvage.vessels.dynamics`, where they live).

Kept as the import path the rest of the package and users' code use for the dynamics:
`vessel_derivative`, `advance_components`, `advance_state`, `actuate_propeller`, ...
"""

from usv_salvage.vessels.dynamics import (
    DEFAULT_PLANT_SUBSTEP_S,
    N_STATE,
    S_PSI,
    S_R,
    S_U,
    S_V,
    S_X,
    S_Y,
    STATE_NAMES,
    actuate_propeller,
    advance_batch,
    advance_components,
    advance_state,
    carry_with_water,
    drive_commanded,
    drive_open_loop,
    propeller_thrust_n,
    rk4_components,
    state_derivative_batch,
    surge_drag_n,
    surge_force_n,
    vessel_derivative,
)

__all__ = [
    "DEFAULT_PLANT_SUBSTEP_S",
    "N_STATE",
    "STATE_NAMES",
    "S_PSI",
    "S_R",
    "S_U",
    "S_V",
    "S_X",
    "S_Y",
    "actuate_propeller",
    "advance_batch",
    "advance_components",
    "advance_state",
    "carry_with_water",
    "drive_commanded",
    "drive_open_loop",
    "propeller_thrust_n",
    "rk4_components",
    "state_derivative_batch",
    "surge_drag_n",
    "surge_force_n",
    "vessel_derivative",
]
