"""Kind "path": follow a path with a guidance law and the heading/speed controller (Figs. 14-15).

    [path]                    # any spec of usv_salvage.paths.path_from_spec
    type = "cubic"
    waypoints = [[0, 200], [400, 100], [800, 400], [1300, 300]]

    [guidance]
    law = "plos"              # los | ilos | aeclos | alos | plos
    defaults_file = "x.toml"  # optional: another defaults file (as written by guidance.fairness)
    [guidance.plos]           # optional per-law overrides of the shipped, fairly tuned defaults
    horizon_steps = 80

    [follow]
    speed_mps = 5.0           # desired surge speed (Table 1's u_max)

Summary: cte_mean_m, cte_std_m, cte_rmse_m, cte_max_m (definitions and window in
usv_salvage.guidance.metrics: from t = 0 until the closest point first reaches the path end),
guidance, reached_end, time_to_end_s, stats_window_s, path_length_m, beta_abs_max_rad,
curved_fraction.
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any

import numpy as np

from usv_salvage.controller import HeadingSpeedController
from usv_salvage.errors import ParameterError, PathError, ScenarioError
from usv_salvage.guidance import LAW_NAMES, PathFollowingSystem, law_parameters, make_guidance
from usv_salvage.guidance.defaults import read_defaults_file
from usv_salvage.guidance.laws import PAPER_SPEED_MPS
from usv_salvage.guidance.metrics import cte_statistics
from usv_salvage.limits import POSITION_LIMIT_M, top_speed_mps
from usv_salvage.paths import Path, path_from_spec
from usv_salvage.scenarios.base import Scenario, register_kind
from usv_salvage.sim import Environment, SimResult


def read_path(scenario: Scenario) -> Path:
    sec = scenario.section("path")
    if not sec.data:
        raise sec.error("type", "missing: a [path] table with a path spec is required")
    try:
        path = path_from_spec(sec.data)
    except PathError as exc:
        raise ScenarioError(scenario.source, "path", str(exc)) from None
    # Any geometry inside the position bound (a local frame); checked on the built path (its
    # start, end and length), whatever its type.
    ends = (path.point(0.0), path.point(path.length_m))
    if not (np.isfinite(path.length_m) and path.length_m <= 4 * POSITION_LIMIT_M
            and all(abs(float(c)) <= POSITION_LIMIT_M for pt in ends for c in pt)):
        raise ScenarioError(scenario.source, "path", f"expected a path within |x|, |y| <= "
                            f"{POSITION_LIMIT_M:g} m (a local frame); this one runs from {ends[0]} to "
                            f"{ends[1]}, {path.length_m:g} m long")
    return path


def read_guidance(scenario: Scenario) -> tuple[str, dict[str, dict[str, Any]], dict[str, Any] | None]:
    """(law name, per-law overrides, defaults table or None for the shipped one)."""
    sec = scenario.section("guidance")
    law = sec.string("law", "plos")
    if law not in LAW_NAMES:
        raise sec.error("law", f"expected one of {list(LAW_NAMES)}, got {law!r}")
    defaults = None
    if sec.has("defaults_file"):
        fname = FilePath(sec.string("defaults_file"))
        if not fname.is_absolute() and scenario.base_dir is not None:
            fname = scenario.base_dir / fname
        try:
            defaults = read_defaults_file(fname)
        except ParameterError as exc:
            raise sec.error("defaults_file", str(exc)) from None
    overrides: dict[str, dict[str, Any]] = {}
    for name in LAW_NAMES:
        if not sec.has(name):
            continue
        table = sec.section(name)
        values = {key: table.raw(key) for key in list(table.data)}
        try:  # every law's table is checked, not only the selected one: a typo never passes
            law_parameters(name, defaults, **values)
        except ParameterError as exc:
            raise table.error(exc.field, f"{exc.value!r}: expected {exc.expected}") from None
        overrides[name] = values
    sec.finish()
    return law, overrides, defaults


def read_follow(scenario: Scenario) -> float:
    """The follow speed: > 0 (a path is not followed at rest) and at most the vessel's top speed
    through the water."""
    sec = scenario.section("follow")
    top = top_speed_mps(scenario.vessel)
    speed = sec.number("speed_mps", PAPER_SPEED_MPS, positive=True, max_value=top,
                       why=f"the top speed of vessel {scenario.vessel.name!r}")
    sec.finish()
    return speed


@register_kind("path")
class PathKind:
    sections = ("path", "guidance", "follow")

    def validate(self, scenario: Scenario) -> None:
        read_path(scenario)
        read_guidance(scenario)
        read_follow(scenario)

    def build(self, scenario: Scenario) -> PathFollowingSystem:
        path = read_path(scenario)
        law_name, overrides, defaults = read_guidance(scenario)
        law = make_guidance(law_name, scenario.vessel, scenario.gains, defaults=defaults,
                            **overrides.get(law_name, {}))
        controller = HeadingSpeedController(scenario.vessel, scenario.gains)
        return PathFollowingSystem(path, law, controller, read_follow(scenario))

    def environment(self, scenario: Scenario) -> Environment:
        return scenario.environment

    def summarize(self, scenario: Scenario, result: SimResult) -> dict[str, Any]:
        path = read_path(scenario)
        law_name, _, _ = read_guidance(scenario)
        speed = read_follow(scenario)
        d = result.diagnostics
        stats = cte_statistics(d["cross_track_m"], d["s_m"], path.length_m, scenario.dt_control_s)
        n = int(round(stats["stats_window_s"] / scenario.dt_control_s))
        # What the plotter needs to redraw the path and its segmentation.
        result.meta.update({"path": path.to_spec(), "guidance": law_name, "speed_mps": speed,
                            "segmentation_r_max_radps": self._r_max(scenario, law_name)})
        return {
            "guidance": law_name,
            **{k: stats[k] for k in ("cte_mean_m", "cte_std_m", "cte_rmse_m", "cte_max_m")},
            "reached_end": stats["reached_end"],
            "time_to_end_s": stats["time_to_end_s"],
            "stats_window_s": stats["stats_window_s"],
            "path_length_m": path.length_m,
            "beta_abs_max_rad": float(np.max(np.abs(d["beta_rad"][:n]))) if n else 0.0,
            "curved_fraction": float(np.mean(d["curved"][:n])) if n else 0.0,
            "speed_mps": speed,
        }

    @staticmethod
    def _r_max(scenario: Scenario, law_name: str) -> float:
        _, overrides, defaults = read_guidance(scenario)
        params = law_parameters(law_name, defaults, **overrides.get(law_name, {}))
        return float(params.segmentation_r_max_radps)
