"""One command from a trial log to a verified boat: identify, capabilities, settings, gains,
verification.

    result = onboard("trial.csv", "my-boat", OnboardSettings(length_m=2.0, beam_m=1.08,
                     workspace_radius_m=1.5, n_max_rps=20.0))
    SalvageController.from_boat("my-boat")

Steps (each writes into the output directory DIR):
1. identification of the general model from the log (`identify`; DIR/identification.json);
2. capabilities of the identified model (`vessels.capabilities`);
3. salvage settings: the workspace radius the user gives; everything size- or speed-dependent
   the mission controller derives from the boat's model itself (no hand-set number here);
4. gains: the boat-relative tuning study (`data/tuning-boat.toml`, `tuning.scaling`) on the
   identified model (DIR/tuning/);
5. DIR/boat.toml: vessel, gains, [salvage], and the [identification] summary;
6. verification: a Monte Carlo campaign of missions on the identified model with perception
   noise, drop-outs, outliers and current, on ranges scaled to the boat (DIR/verify/ranges.toml:
   target 3-40 boat lengths away, current up to 10 % of the top speed, leeway up to 2 %), run
   by the campaign engine with the default mission controller (`SalvageController.from_boat`);
   its summary goes into boat.toml's [verification].
The figures and report.md are written by `report.write_onboard_report` (the plotting layer).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from usv_salvage.boat import BOAT_FILE, BoatConfig, load_boat
from usv_salvage.errors import ParameterError
from usv_salvage.identify import IdentificationResult, identify, read_trial_log
from usv_salvage.vessels import Capabilities, capabilities

# The scenario the verification campaign varies: the first of these that is built in ("rescue"
# is the default mission controller's scenario once it exists, "mission" the paper's STT).
VERIFY_SCENARIOS = ("rescue", "mission")
TARGET_DISTANCE_LENGTHS = (3.0, 40.0)
CURRENT_TOP_SPEED_FRACTION = 0.10
LEEWAY_TOP_SPEED_FRACTION = 0.02
RANGE_STD_LENGTHS = 0.05


@dataclass(frozen=True)
class OnboardSettings:
    """What the user knows about the boat (data sheet) and how much effort to spend."""

    length_m: float
    beam_m: float
    workspace_radius_m: float
    n_max_rps: float
    name: str = "my-boat"
    surge_mass_kg: float | None = None
    prop_half_spacing_m: float | None = None
    holdout_fraction: float = 0.3
    fixed: dict[str, float] = field(default_factory=dict)
    tune_evaluations: int = 60
    tune_seed: int = 0
    verify_runs: int = 100
    verify_seed: int = 0
    workers: int | None = None

    def __post_init__(self) -> None:
        for key in ("length_m", "beam_m", "workspace_radius_m", "n_max_rps"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
                    or value <= 0.0:
                raise ParameterError(key, value, "a finite number > 0", "onboard")
        for key, low in (("tune_evaluations", 1), ("verify_runs", 0)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParameterError(key, value, f"a whole number >= {low}", "onboard")


@dataclass
class OnboardResult:
    identification: IdentificationResult
    capabilities: Capabilities
    boat: BoatConfig
    out_dir: Path
    tuning: Any = None
    verify: dict[str, Any] | None = None
    verify_ranges: dict[str, Any] | None = None
    log: Any = None
    wall_s: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The `--json` object."""
        v = self.identification.validation
        caps = self.capabilities
        out: dict[str, Any] = {
            "boat": str(self.out_dir / BOAT_FILE),
            "validation_nrmse": {**{k.split("_")[0]: float(x) for k, x in v.nrmse.items()},
                                 "max": float(v.nrmse_max)},
            "capabilities": {"top_speed_mps": caps.top_speed_mps,
                             "top_speed_astern_mps": caps.top_speed_astern_mps,
                             "stopping_distance_m": caps.stopping_distance_m,
                             "stopping_time_s": caps.stopping_time_s,
                             "spin_rate_radps": caps.spin_rate_radps,
                             "min_turn_radius_m": caps.min_turn_radius_m},
            "gains": self.boat.gains.to_dict(),
            "tune_j_best": None if self.tuning is None else float(self.tuning.j_best),
            "gains_at_bounds": {} if self.tuning is None else self.tuning.gains_at_bounds(),
            "verify": self.verify,
            "wall_s": dict(self.wall_s),
        }
        return out


def verify_scenario() -> str:
    from usv_salvage.scenarios import builtin_names

    names = builtin_names()
    return next(n for n in VERIFY_SCENARIOS if n in names)


def verification_ranges(length_m: float, caps: Capabilities, scenario: str) -> dict[str, Any]:
    """The verification campaign's ranges for this boat (module docstring), as a ranges file's
    mapping. The duration covers the farthest target three times over at cruise plus 150 s for
    the terminal approach and the capture window."""
    d_lo, d_hi = (f * length_m for f in TARGET_DISTANCE_LENGTHS)
    duration = 3.0 * d_hi / caps.cruise_speed_mps + 150.0
    full = [-math.pi, math.pi]
    return {
        "campaign": {"scenario": scenario, "duration_s": float(f"{duration:.4g}")},
        "target": {"drift_with_current": True},
        "inputs": {
            "target_distance_m": [float(f"{d_lo:.4g}"), float(f"{d_hi:.4g}")],
            "target_bearing_rad": full,
            "drift_speed_mps": [0.0, float(f"{LEEWAY_TOP_SPEED_FRACTION * caps.top_speed_mps:.3g}")],
            "drift_direction_rad": full,
            "current_speed_mps": [0.0, float(f"{CURRENT_TOP_SPEED_FRACTION * caps.top_speed_mps:.3g}")],
            "current_direction_rad": full,
            "initial_heading_rad": full,
            "bearing_std_rad": [0.0, 0.02],
            "range_std_m": [0.0, float(f"{RANGE_STD_LENGTHS * length_m:.3g}")],
            "dropout_probability": [0.0, 0.2],
            "outlier_probability": [0.0, 0.05],
        },
    }


def write_ranges(data: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("# Verification ranges written by `usv-salvage onboard`, scaled to the boat\n"
                    "# (usv_salvage.onboard.verification_ranges). Edit and rerun with\n"
                    "# `usv-salvage montecarlo --boat DIR --ranges THIS_FILE`.\n" + tomli_w.dumps(data))
    return path


def verify_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """The [verification] figures of a campaign summary (hull contacts: the mission controller's
    count when it reports one, else the runs whose target entered the hull rectangle)."""
    contacts = summary.get("hull_contacts", summary.get("hull_overlap_runs"))
    out = {"runs": int(summary["runs"]), "success_rate": float(summary["success_rate"]),
           "success_rate_ci95": [float(x) for x in summary.get("success_rate_ci95", [math.nan] * 2)],
           "captured": int(summary.get("captured", 0)), "failed_runs": int(summary.get("failed_runs", 0)),
           "failures_by_cause": {str(k): int(v) for k, v in summary.get("failures_by_cause", {}).items()},
           "wall_s": float(summary.get("wall_s", math.nan))}
    if contacts is not None:
        out["hull_contacts"] = int(contacts)
        out["hull_contacts_source"] = "hull_contacts" if "hull_contacts" in summary else "hull_overlap_runs"
    return out


def onboard(log_path: str | Path, out_dir: str | Path, settings: OnboardSettings,
            say: Callable[[str], None] | None = None, progress: bool = True) -> OnboardResult:
    """Run the whole pipeline (module docstring); returns what it measured and wrote."""
    from usv_salvage.salvage import SalvageController

    say = say or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    walls: dict[str, float] = {}
    t0 = time.perf_counter()
    cpu0 = time.process_time()

    say("identify: fitting the general model to the trial log")
    log = read_trial_log(log_path)
    ident = identify(log, length_m=settings.length_m, beam_m=settings.beam_m, n_max_rps=settings.n_max_rps,
                     surge_mass_kg=settings.surge_mass_kg, prop_half_spacing_m=settings.prop_half_spacing_m,
                     holdout_fraction=settings.holdout_fraction, fixed=settings.fixed, name=settings.name)
    vessel = ident.vessel
    walls["identify"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    say("capabilities: top speed, stopping, spin rate, turning radius of the identified model")
    caps = capabilities(vessel)
    salvage = {"workspace_radius_m": float(settings.workspace_radius_m)}
    walls["capabilities"] = time.perf_counter() - t1

    t1 = time.perf_counter()
    from usv_salvage.tuning import tune, write_study
    from usv_salvage.tuning.config import boat_config_path, load_tuning_config

    say(f"tune: {settings.tune_evaluations} evaluations of the boat-relative study on the identified model")
    config = load_tuning_config(boat_config_path()).for_vessel(vessel)
    tuning = tune(config, evaluations=settings.tune_evaluations, seed=settings.tune_seed)
    write_study(tuning, out / "tuning")
    gains = tuning.best.gains
    walls["tune"] = time.perf_counter() - t1

    sections = {"identification": {**ident.summary(), "capabilities": caps.to_dict(),
                                   "tuning": _tuning_summary(tuning)}}
    boat = BoatConfig(name=settings.name, vessel=vessel, gains=gains, salvage=salvage,
                      description=f"identified by usv-salvage onboard from {log.source}",
                      sections=sections, source=str(out / BOAT_FILE))
    SalvageController.from_boat(boat)  # the settings fit the boat (an error says which does not)
    boat.write(out)
    (out / "identification.json").write_text(json.dumps(
        {"summary": ident.summary(), "parameters": {k: p.to_dict() for k, p in ident.parameters.items()},
         "coverage": ident.coverage, "fit": {k: v for k, v in ident.stats.items() if k != "start"}},
        indent=2, default=str))

    verify = None
    t1 = time.perf_counter()
    ranges = verification_ranges(settings.length_m, caps, verify_scenario())
    path = write_ranges(ranges, out / "verify" / "ranges.toml")
    if settings.verify_runs > 0:
        from usv_salvage.campaign import Ranges, run_campaign
        from usv_salvage.campaign.runners import MissionRun

        r = Ranges.from_dict(ranges, str(path))
        say(f"verify: {settings.verify_runs} missions on the identified model ({r.scenario} scenario)")
        run_fn = MissionRun(r.scenario, r.duration_s, r.drift_with_current, boat=str(out.resolve()))
        camp = run_campaign(settings.verify_runs, seed=settings.verify_seed, out_dir=out / "verify", ranges=r,
                            run_fn=run_fn, workers=settings.workers, progress=progress)
        verify = verify_summary(camp.summary)
        verify["scenario"] = r.scenario
        boat = BoatConfig(name=boat.name, vessel=boat.vessel, gains=boat.gains, salvage=boat.salvage,
                          description=boat.description, sections={**boat.sections, "verification": verify},
                          source=boat.source)
        boat.write(out)
    walls["verify"] = time.perf_counter() - t1
    walls["total"] = time.perf_counter() - t0
    walls["cpu_this_process"] = time.process_time() - cpu0
    load_boat(out)  # what was written reads back
    return OnboardResult(identification=ident, capabilities=caps, boat=boat, out_dir=out, tuning=tuning,
                         verify=verify, verify_ranges=ranges, log=log, wall_s=walls)


def _tuning_summary(result: Any) -> dict[str, Any]:
    if result is None:
        return {}
    s = result.summary()
    return {"study": s["config"], "j_best": s["j_best"], "j_initial": s["j_initial"],
            "evaluations": s["evaluations"], "seed": s["seed"], "gains_at_bounds": s["gains_at_bounds"],
            "manoeuvre": s.get("manoeuvre", {})}
