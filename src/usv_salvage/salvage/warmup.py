"""Start-up of the salvage controllers: compile every kernel `update` can reach before the
first control period (both `PaperSalvageController` and `PredictiveSalvageController`).

Numba compiles a kernel on its first call (or loads it from the on-disk cache, a few ms each);
left to the control loop, that would be paid inside `update` (docs/decisions.md, "Start-up:
compile in the construction"). So the construction runs throwaway copies of the controller (same
vessel, gains, guidance law and parameters) in closed loop with the package's vessel model
through two short synthetic missions that pass every phase and stage:
  A. a drifting target 1.5 x the rapid-resume distance away, abeam, in a current: pivot, rapid
     approach along a Dubins path, braking, terminal tracking (stationary logic), holding; with
     missing, rejected and body-frame observations on the way;
  B. terminal tracking only, water model "none", a target moving at 0.5 m/s: the moving logic.
The predictive controller is one compiled kernel (`mission.kernels.mission_step`, which Numba
compiles with everything it calls on its first call) behind the input checks; its throwaway
copy flies mission A (a target 1.5 x its resume distance away) with the same odd inputs.
The kernels' types do not depend on the parameter values (every input is a float64 after
validation), so once per process and (vessel type, guidance law or "predictive") is enough;
later controllers skip it. `tests/test_startup.py` checks that no kernel compiles inside `update` after this,
over missions and fuzzed inputs it did not see.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

_DONE: set[tuple[str, str]] = set()


def _is_predictive(ctrl: Any) -> bool:
    from usv_salvage.salvage.mission.controller import PredictiveSalvageController

    return isinstance(ctrl, PredictiveSalvageController)


def warm_up_key(ctrl: Any) -> tuple[str, str]:
    kind = "predictive" if _is_predictive(ctrl) else str(ctrl.guidance_law)
    return (type(ctrl.vessel).__name__, kind)


def _missions(ctrl: Any) -> list[tuple[Any, ...]]:
    """(a factory of the throwaway replica, target start, target velocity, current, steps) per
    synthetic mission."""
    vessel = ctrl.vessel
    if _is_predictive(ctrl):
        from usv_salvage.salvage.mission.controller import PredictiveSalvageController

        far = 1.5 * ctrl.derived["resume_distance_m"]
        return [(lambda: PredictiveSalvageController(vessel, ctrl.settings, ctrl.dt_s, warm_up=False),
                 (0.0, far), (0.0, -0.3), (0.0, -0.3), 300)]
    from usv_salvage.salvage.controller import SalvageController

    base = ctrl.params
    far = 1.5 * base.rapid_resume_m(vessel)

    def paper(params: Any) -> Any:
        return lambda: SalvageController(vessel, params, ctrl.gains, ctrl.guidance_law,
                                         ctrl.guidance_overrides, warm_up=False)

    return [(paper(params), *mission)
            for params, *mission in (
                (replace(base, rapid_approach_enabled=True), (0.0, far), (0.0, -0.3), (0.0, -0.3), 2500),
                (replace(base, rapid_approach_enabled=False, water_velocity_model="none"),
                 (15.0, 15.0), (0.5, 0.0), (0.0, 0.0), 600))]


def warm_up_controller(ctrl: Any) -> float:
    """Run the synthetic missions once for this controller's kind; seconds spent (0.0 if done)."""
    key = warm_up_key(ctrl)
    if key in _DONE:
        return 0.0
    t0 = time.perf_counter()
    for make, start, target_v, current, steps in _missions(ctrl):
        try:
            _fly(make(), start, target_v, current, steps)
        except Exception:  # noqa: BLE001 - best effort: a warm-up must never break construction
            continue
    _DONE.add(key)
    seconds = time.perf_counter() - t0
    logging.getLogger("usv_salvage.salvage").info(
        "%s warm-up (%s, %s): every kernel update can reach compiled or loaded in %.1f s",
        type(ctrl).__name__, key[0], key[1], seconds)
    return seconds


def _fly(replica: Any, target_xy: tuple[float, float], target_v: tuple[float, float],
         current: tuple[float, float], steps: int) -> None:
    from usv_salvage.model import actuate_propeller, advance_state
    from usv_salvage.types import VesselState

    p = replica.vessel.as_array()
    dt = replica.clock.nominal_dt_s
    n_sub = max(1, int(math.ceil(dt / 0.02 - 1e-9)))
    state = np.zeros(6)
    n_l = n_r = 0.0
    holding = 0
    for k in range(steps):
        t = k * dt
        xt, yt = target_xy[0] + target_v[0] * t, target_xy[1] + target_v[1] * t
        bearing = math.atan2(yt - state[1], xt - state[0])
        rng = math.hypot(xt - state[0], yt - state[1])
        nav = VesselState.from_array(state)
        if k % 11 == 5:
            out = replica.update(t, nav)                                   # not seen
        elif k % 13 == 7:
            out = replica.update(t, nav, float("nan"), rng)                # rejected
        elif k % 17 == 3:
            out = replica.update(t, nav, bearing - nav.psi_rad, rng, bearing_frame="body")
        elif k % 19 == 9:
            out = replica.update(t, nav, np.float32(bearing), np.float32(rng), dt_s=dt)
        else:
            out = replica.update(t, nav, bearing, rng)
        n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, dt)
        n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, dt)
        advance_state(state, n_l, n_r, p, current[0], current[1], dt, n_sub, state)
        if not np.all(np.isfinite(state)):
            return
        holding = holding + 1 if out.phase == "holding" else 0
        if holding > 100:
            return
