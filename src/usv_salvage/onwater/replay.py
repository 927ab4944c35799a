"""Replay a flight log at the desk: rebuild the companion's core from the log's metadata, run it
on every recorded period's inputs, and compare what it decides with what was recorded.

The core (state machine, failsafes, controller, command mapping) is a pure function of its
inputs (`core.py`), so the comparison is exact: the JSON of every replayed output must equal
the recorded one, float for float. A difference means the code, the configuration or the
controller is not what ran on the water. The controller is the one the log names (`controller`
with its settings in `salvage`; a log without it, format 1, flew the published STT), and a
predictive controller's derived settings are compared with the recorded ones by name.
`replay_log` also turns the log into a `SimResult` (own state, commands, phases, the observed
target) for the mission figure.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.onwater.boat import CONTROLLERS, CompanionBoat, settings_hint, trial_boat
from usv_salvage.onwater.core import CompanionCore, CompanionSettings, CycleInputs
from usv_salvage.onwater.recorder import FORMAT, dumps, read_log
from usv_salvage.onwater.runner import controller_factory_for, controller_meta
from usv_salvage.onwater.trial import TrialPlan
from usv_salvage.params import ControllerGains
from usv_salvage.salvage import SalvageParams
from usv_salvage.sim.result import SimResult
from usv_salvage.vessels import vessel_from_mapping

FORMAT1 = "usv-salvage flight log 1"  # no `controller` in the meta: it could only fly the published STT
FORMATS = (FORMAT1, FORMAT)
FORMAT1_CLASSES = (
    "usv_salvage.salvage.controller.SalvageController",
    "usv_salvage.onwater.trial.TrialController",
)


@dataclass
class ReplayReport:
    cycles: int = 0
    controller_cycles: int = 0
    commands: int = 0
    mismatches: int = 0
    first_mismatch: dict[str, Any] | None = None
    phases: dict[str, int] = field(default_factory=dict)
    states: dict[str, int] = field(default_factory=dict)
    controller: str = ""
    settings_difference: str | None = None  # a derived setting that is not what was recorded

    @property
    def identical(self) -> bool:
        return self.cycles > 0 and self.mismatches == 0 and self.settings_difference is None

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["identical"] = self.identical
        return d


def log_controller(meta: dict[str, Any]) -> str | None:
    """The controller a log names: `controller` (format 2; None for a trial before the boat had a
    model), else the published STT (format 1, whose `controller_class` must then be it or the
    trial player)."""
    fmt = meta.get("format")
    if fmt not in FORMATS:
        raise ParameterError("format", fmt, f"one of {list(FORMATS)} (a usv-salvage flight log)",
                             "flight log meta")
    if fmt != FORMAT1:
        if "controller" not in meta:
            raise ParameterError("controller", None, f"one of {list(CONTROLLERS)} (a {fmt!r} log "
                                 "names the controller that ran)", "flight log meta")
        return meta["controller"]
    cls = meta.get("controller_class")
    if cls not in FORMAT1_CLASSES:
        raise ParameterError("controller_class", cls, f"one of {list(FORMAT1_CLASSES)} (a "
                             f"{FORMAT1!r} log flew the published STT)", "flight log meta")
    return "paper"


def _section(name: str, build: Any, data: Any) -> Any:
    try:
        return build(data)
    except ParameterError as exc:
        raise ParameterError(f"{name}.{exc.field}", exc.value, exc.expected, "flight log meta") from None


def _positive(meta: dict[str, Any], name: str, low: float, high: float) -> float:
    v = meta.get(name)
    if isinstance(v, bool) or not isinstance(v, int | float) or not low <= v <= high:
        raise ParameterError(name, v, f"a number in [{low:g}, {high:g}]", "flight log meta")
    return float(v)


def boat_from_meta(meta: dict[str, Any]) -> CompanionBoat:
    """The boat, the controller and its settings as the log's meta records them; every missing or
    bad value is a ParameterError naming the meta field."""
    if not isinstance(meta, dict):
        raise ParameterError("meta", meta, "a JSON object", "flight log meta")
    missing = [k for k in ("format", "autopilot", "settings", "rate_hz", "n_max_rps") if k not in meta]
    if meta.get("vessel") is not None:
        missing += [k for k in ("boat", "gains", "salvage") if k not in meta]
    if missing:
        raise ParameterError(missing[0], None, "a value (every usv-salvage flight log records it)",
                             "flight log meta")
    controller = log_controller(meta)
    autopilot = _section("autopilot", AutopilotConfig.from_mapping, meta["autopilot"])
    if meta.get("vessel") is None:  # a trial run before the boat had a model
        return trial_boat(meta["n_max_rps"], autopilot)
    if controller not in CONTROLLERS:
        raise ParameterError("controller", controller, f"one of {list(CONTROLLERS)}", "flight log meta")
    salvage = meta["salvage"]
    try:
        settings = CONTROLLERS[controller].from_mapping(salvage)
    except ParameterError as exc:
        raise ParameterError(f"salvage.{exc.field}", exc.value, exc.expected + settings_hint(
            controller, exc.field), "flight log meta") from None
    return CompanionBoat(
        meta["boat"],
        _section("vessel", vessel_from_mapping, meta["vessel"]),
        _section("gains", ControllerGains.from_mapping, meta["gains"]),
        settings,
        autopilot,
        controller=controller,
    )


def _settings_difference(meta: dict[str, Any], now: dict[str, Any]) -> str | None:
    """The first derived setting (by name) that the code now derives differently from the log."""
    derived = now["derived_settings"]
    if derived is None:
        return None
    recorded = meta.get("derived_settings")
    if not isinstance(recorded, dict):
        raise ParameterError("derived_settings", recorded, "the predictive controller's derived "
                             "settings (an object of name: number)", "flight log meta")
    derived = json.loads(dumps(derived))
    for name in sorted(set(recorded) | set(derived)):
        if recorded.get(name) != derived.get(name):
            return f"derived_settings.{name}: recorded {recorded.get(name)!r}, now {derived.get(name)!r}"
    return None


def _core_for(meta: dict[str, Any], boat: CompanionBoat) -> tuple[CompanionCore, TrialPlan | None, float]:
    """The companion core the log's meta describes (its settings, controller and control period)."""
    trial = TrialPlan.from_rows(meta["trial_plan"]) if meta.get("trial_plan") else None
    rate_hz = _positive(meta, "rate_hz", 0.5, 100.0)
    dt_s = 1.0 / rate_hz if meta["format"] == FORMAT1 else _positive(meta, "controller_dt_s", 1e-3, 2.0)
    settings = meta["settings"]
    if not isinstance(settings, dict) or set(settings) - set(CompanionSettings.__dataclass_fields__):
        raise ParameterError("settings", settings, "an object of CompanionSettings fields "
                             f"({', '.join(CompanionSettings.__dataclass_fields__)})", "flight log meta")
    factory = controller_factory_for(boat, trial, dt_s)
    if trial is None:
        try:  # the settings against the vessel, checked here rather than in the first period
            factory()
        except ParameterError as exc:
            known = boat.salvage is not None and exc.field in type(boat.salvage).field_names()
            raise ParameterError(f"salvage.{exc.field}" if known else exc.field, exc.value, exc.expected,
                                 "flight log meta") from None
    core = CompanionCore(
        _section("settings", lambda d: CompanionSettings(**d), settings),
        factory,
        boat.n_max_rps,
        boat.autopilot,
        boat.vessel.length_m if boat.vessel is not None else 0.0,
    )
    return core, trial, dt_s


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
    try:
        boat = boat_from_meta(meta)
        core, trial, dt_s = _core_for(meta, boat)
        settings_difference = _settings_difference(meta, controller_meta(boat, trial, dt_s))
    except ParameterError as exc:
        raise ScenarioError(
            str(path), f"meta.{exc.field}", f"{exc.value!r}: expected {exc.expected}"
        ) from None
    rep = ReplayReport(controller="trial" if trial is not None else
                       ("" if boat.is_trial_only else boat.controller))
    rep.settings_difference = settings_difference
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
            hull_length_m=boat.vessel.length_m,
            hull_beam_m=boat.vessel.beam_m,
        )
        if isinstance(boat.salvage, SalvageParams):  # the published STT's auxiliary circle
            summary["aux_radius_m"] = boat.salvage.aux_radius_m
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
