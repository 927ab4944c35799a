"""Compiled loops of the identification (the package's actuator block run over a whole log)."""

from __future__ import annotations

from usv_salvage._jit import njit
from usv_salvage.model import actuate_propeller


@njit
def actuate_sequence(cmd, n0, p, dt_s, out):
    """Applied speeds of one propeller through `actuate_propeller` from commands cmd (K,): out[0]
    = n0, out[k] = actuate(cmd[k], out[k - 1], dt_s[k - 1]) (the simulator's order: the speed
    applied over period k responds to the command of period k)."""
    out[0] = n0
    for k in range(1, cmd.shape[0]):
        out[k] = actuate_propeller(cmd[k], out[k - 1], p, dt_s[k - 1])
