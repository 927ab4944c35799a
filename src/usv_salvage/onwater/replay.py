"""Replay a flight log at the desk: rebuild the companion's core from the log's metadata, run it
on every recorded period's inputs, and compare what it decides with what was recorded.

The core (state machine, failsafes, controller, command mapping) is a pure function of its
inputs (`core.py`), so the comparison is exact: the JSON of every replayed output must equal
the recorded one, float for float. A difference means the code, the configuration or the
controller is not what ran on the water. `replay_log` also turns the log into a `SimResult`
(own state, commands, phases, the observed target) for the mission figure.
"""

from __future__ import annotations

import importlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.onwater.boat import CompanionBoat, trial_boat
from usv_salvage.onwater.core import CompanionCore, CompanionSettings, CycleInputs
from usv_salvage.onwater.recorder import dumps, read_log
from usv_salvage.onwater.runner import controller_factory_for
from usv_salvage.onwater.trial import TrialPlan
from usv_salvage.params import ControllerGains
from usv_salvage.salvage import SalvageParams
from usv_salvage.sim.result import SimResult
from usv_salvage.vessels import vessel_from_mapping


@dataclass
class ReplayReport:
    cycles: int = 0
    controller_cycles: int = 0
    commands: int = 0
    mismatches: int = 0
    first_mismatch: dict[str, Any] | None = None
    phases: dict[str, int] = field(default_factory=dict)
    states: dict[str, int] = field(default_factory=dict)

    @property
    def identical(self) -> bool:
        return self.cycles > 0 and self.mismatches == 0

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["identical"] = self.identical
        return d


def boat_from_meta(meta: dict[str, Any]) -> CompanionBoat:
    autopilot = AutopilotConfig.from_mapping(meta["autopilot"])
    if meta.get("vessel") is None:  # a trial run before the boat had a model
        return trial_boat(meta["n_max_rps"], autopilot)
    return CompanionBoat(
        meta["boat"],
        vessel_from_mapping(meta["vessel"]),
        ControllerGains.from_mapping(meta["gains"]),
        SalvageParams.from_mapping(meta["salvage"]),
        autopilot,
    )


def _controller_class(path: str) -> Any:
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _diff(a: Any, b: Any, where: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = _diff(a.get(k), b.get(k), f"{where}.{k}" if where else k)
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _diff(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{where}: recorded {b!r}, replayed {a!r}"


def replay_log(path: str | Path) -> tuple[ReplayReport, SimResult]:
    meta, cycles, _other = read_log(path)
    boat = boat_from_meta(meta)
    trial = TrialPlan.from_rows(meta["trial_plan"]) if meta.get("trial_plan") else None
    core = CompanionCore(
        CompanionSettings(**meta["settings"]),
        controller_factory_for(boat, _controller_class(meta["controller_class"]), trial),
        boat.n_max_rps,
        boat.autopilot,
    )
    rep = ReplayReport()
    for c in cycles:
        inputs = CycleInputs.from_dict(c["inputs"])
        out = json.loads(dumps(core.step(inputs).to_dict()))
        rep.cycles += 1
        rec = c["outputs"]
        rep.states[rec["state"]] = rep.states.get(rec["state"], 0) + 1
        if rec.get("control") is not None:
            rep.controller_cycles += 1
            phase = rec["control"]["phase"]
            rep.phases[phase] = rep.phases.get(phase, 0) + 1
        if rec["command"].get("kind", "none") != "none":
            rep.commands += 1
        if out != rec:
            rep.mismatches += 1
            if rep.first_mismatch is None:
                rep.first_mismatch = {
                    "cycle": rep.cycles - 1,
                    "t_s": inputs.t_s,
                    "difference": _diff(out, rec),
                }
    return rep, result_from_cycles(meta, cycles, boat)


def result_from_cycles(meta: dict[str, Any], cycles: list[dict[str, Any]], boat: CompanionBoat) -> SimResult:
    """The log as a SimResult (rows: periods with a navigation state)."""
    rows = [c for c in cycles if c["inputs"].get("nav") is not None]
    n = len(rows)
    t = np.array([c["inputs"]["t_s"] for c in rows], dtype=float)
    if n:
        t = t - t[0]
    names = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")
    states = np.array([[c["inputs"]["nav"][k] for k in names] for c in rows], dtype=float).reshape(n, 6)
    n_cmd = np.zeros((n, 2))
    psi_d = states[:, 2].copy()
    u_d = np.zeros(n)
    phase = []
    target = np.full((n, 2), np.nan)
    diag: dict[str, np.ndarray] = {}
    for k, c in enumerate(rows):
        ctrl = c["outputs"].get("control")
        if ctrl is not None:
            n_cmd[k] = (ctrl["n_left_rps"], ctrl["n_right_rps"])
            psi_d[k], u_d[k] = ctrl["psi_d_rad"], ctrl["u_d_mps"]
            phase.append(ctrl["phase"])
            for key, value in ctrl["diagnostics"].items():
                diag.setdefault(key, np.full(n, np.nan))[k] = np.nan if value is None else value
        else:
            phase.append(c["outputs"]["state"])
        xy = c.get("io", {}).get("target_xy_m")
        if xy is not None:
            target[k] = xy
    have = ~np.isnan(target[:, 0])
    target_xy = None
    summary: dict[str, Any] = {}
    if boat.salvage is not None and boat.vessel is not None:
        summary.update(
            workspace_radius_m=boat.salvage.workspace_radius_m,
            aux_radius_m=boat.salvage.aux_radius_m,
            hull_length_m=boat.vessel.length_m,
            hull_beam_m=boat.vessel.beam_m,
        )
    if have.any():
        first = int(np.argmax(have))
        target[:first] = target[first]
        for k in range(first + 1, n):  # hold the last observation between observations
            if not have[k]:
                target[k] = target[k - 1]
        target_xy = target
        d = np.hypot(target[:, 0] - states[:, 0], target[:, 1] - states[:, 1])
        summary["final_distance_m"] = float(d[-1])
        summary["final_heading_rad"] = float(states[-1, 2])
        cap = diag.get("captured_est")
        summary["captured"] = bool(cap is not None and cap[-1] == 1.0)
    return SimResult(
        time_s=t,
        states=states,
        n_cmd_rps=n_cmd,
        n_act_rps=n_cmd.copy(),
        psi_d_rad=psi_d,
        u_d_mps=u_d,
        phase=np.array(phase, dtype=object),
        diagnostics=diag,
        target_xy_m=target_xy,
        meta={
            "kind": "mission",
            "summary": summary,
            "description": f"flight log: {meta.get('boat')} via {meta.get('connect')} "
            f"({meta['settings']['output']})",
        },
    )


def first_capture_s(result: SimResult, window_s: float = 10.0) -> float | None:
    """Start of the first interval of at least window_s with the observed target inside the
    starboard workspace (from the controller's own estimate flag)."""
    cap = result.diagnostics.get("captured_est")
    if cap is None:
        return None
    t = result.time_s
    start = None
    for k in range(len(t)):
        if cap[k] == 1.0:
            if start is None:
                start = t[k]
            if t[k] - start >= window_s:
                return float(start)
        else:
            start = None
    return None
