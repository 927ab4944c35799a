"""Section 4.2.3 (Figs. 16-17), the full STT mission and section 5 (the experiment, simulated).

Runs the four built-in scenarios `target-stationary`, `target-moving`, `mission`, `experiment`,
draws their figures, puts the paper's figures beside ours, and checks robustness to perception
noise (three seeds per scenario). Also holds the documented procedure that produced the
experiment boat's controller gains (`tune_experiment_gains`; run it with
``python -m usv_salvage.experiments.target --tune-experiment-gains OUT``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from usv_salvage.experiments import Claim, Experiment, ExperimentOutcome, paper_scenario
from usv_salvage.scenarios import run_scenario

SCENARIOS = ("target-stationary", "target-moving", "mission", "experiment")
FIGURES = {"target-stationary": "Fig. 16", "target-moving": "Fig. 17", "mission": "Figs. 3/11",
           "experiment": "Fig. 20"}
# What the paper reports (section 4.2.3 and 5.2).
PAPER = {
    "target-stationary": {"final heading (rad)": 0.87, "speed 0 until (s)": 90.0, "final distance (m)": 3.20},
    "target-moving": {"distance peak (s)": 5.5, "final distance (m)": 3.9},
    "mission": {},
    "experiment": {"final distance (m)": "< 1.13"},
}
NOISE = {"bearing_std_rad": 0.01, "range_std_m": 0.1, "dropout_probability": 0.1}
NOISE_SEEDS = (1, 2, 3)

# The tuning study of the experiment boat's gains (the packaged default study, data/tuning.toml,
# with the boat swapped and the manoeuvre scaled to it). Only the controller step response enters
# it; no salvage outcome does.
EXPERIMENT_TUNING_CHANGES = {
    "vessel.preset": "paper-experiment",
    "manoeuvre.speed_step_mps": 0.5,      # its terminal-tracking speeds (approach 1 m/s is 1/3 of top)
    "manoeuvre.duration_cap_s": 200.0,    # the boat is ~10x slower than paper-sim (a_max 0.024 m/s^2)
    "objective.w1_s_per_m": 2.0,          # = 1 / speed step, so both channels weigh alike (as shipped)
}


def experiment_tuning_config() -> Any:
    """The packaged tuning study with `EXPERIMENT_TUNING_CHANGES` applied."""
    import tomllib

    from usv_salvage.tuning import default_config_path, parse_tuning_config

    data = tomllib.loads(Path(default_config_path()).read_text())
    for dotted, value in EXPERIMENT_TUNING_CHANGES.items():
        table, key = dotted.split(".")
        data.setdefault(table, {})[key] = value
    data["description"] = "Experimental boat (Table 5): speed step 0 -> 0.5 m/s, heading step 0.5 rad"
    return parse_tuning_config(data, "experiments.target:experiment_tuning_config")


def tune_experiment_gains(out_dir: Path | None = None) -> Any:
    """Run the study (seed 0, the file's 60 evaluations) and, if out_dir, write it out."""
    from usv_salvage.tuning import tune, write_study

    result = tune(experiment_tuning_config())
    if out_dir is not None:
        write_study(result, out_dir)
    return result


def _fmt(value: Any, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _noisy(name: str):
    sc = paper_scenario(name)
    for key, value in NOISE.items():
        sc = sc.with_value("sensor", key, value)
    return sc


def run_target_experiments(out_dir: Path) -> ExperimentOutcome:
    outcome = ExperimentOutcome("Terminal tracking and the full STT mission (section 4.2.3, Figs. 16-17; "
                                "section 5, Fig. 20)")
    runs = {}
    for name in SCENARIOS:
        run = run_scenario(paper_scenario(name))
        runs[name] = run
        s = run.summary
        outcome.summaries[name] = s
        path = out_dir / f"{name}.png"
        run.result.plot(path, title=f"{name} (cf. {FIGURES[name]})", paper=PAPER[name] or None)
        outcome.figures.append(path)
        run.result.to_csv(out_dir / f"{name}.csv")

    st, mv, mi, ex = (runs[n].summary for n in SCENARIOS)
    approach = runs["target-stationary"].result
    in_approach = approach.diagnostics["stage_code"] == 1.0
    u_approach = float(approach.u_mps[in_approach].max()) if in_approach.any() else float("nan")
    outcome.claims += [
        Claim("Fig. 16a: heading converges at 0.87 rad", "0.87 rad",
              f"{st['final_heading_rad']:.3f} rad (eq. 18 gives 0.893 rad at the start)",
              abs(st["final_heading_rad"] - 0.87) < 0.05),
        Claim("Fig. 16b: speed 0 while the heading converges, then 1 m/s, then brake",
              "0 until ~90 s, then 1 m/s",
              f"0 until {_fmt(st['approach_start_s'], 1)} s, then max {u_approach:.2f} m/s, brake, "
              f"final {st['final_speed_mps']:.3f} m/s",
              in_approach.any() and 0.9 <= u_approach <= 1.2 and abs(st["final_speed_mps"]) < 0.1),
        Claim("Fig. 16b: the heading is stable only after ~90 s", "~90 s",
              f"{_fmt(st['approach_start_s'], 1)} s (our PID turns in place faster)",
              st["approach_start_s"] is not None and abs(st["approach_start_s"] - 90.0) < 20.0),
        Claim("Fig. 16d: stationary target held in the starboard workspace", "yes (3.20 m < radius)",
              f"captured {_fmt(st['captured'])}, {st['final_distance_m']:.2f} m < "
              f"{st['workspace_radius_m']:.2f} m, starboard {_fmt(st['target_on_starboard'])}",
              st["captured"] and not st["hull_overlap"] and st["min_distance_m"] > 0.0),
        Claim("Fig. 16: final distance", "3.20 m",
              f"{st['final_distance_m']:.2f} m (brakes at the tangent point, ~R_s = 5 m; the HOLD "
              "step towards the band middle still under way)",
              abs(st["final_distance_m"] - 3.20) < 1.0),
        Claim("Fig. 17b: distance first grows, peaks at ~5.5 s", "5.5 s",
              f"{_fmt(mv['first_distance_peak_s'], 1)} s",
              mv["first_distance_peak_s"] is not None and abs(mv["first_distance_peak_s"] - 5.5) <= 3.0),
        Claim("Fig. 17b: distance converges to ~3.9 m, within the salvage radius", "~3.9 m",
              f"{mv['final_distance_m']:.2f} m, captured {_fmt(mv['captured'])}",
              mv["captured"] and abs(mv["final_distance_m"] - 3.9) < 1.0),
        Claim("Fig. 17c: the USV ends moving with the target (0.5 m/s)", "0.5 m/s",
              f"{mv['final_speed_mps']:.2f} m/s", abs(mv["final_speed_mps"] - 0.5) < 0.25),
        Claim("Mission (Figs. 3, 11): rapid approach, brake inside 10 L, terminal tracking, capture",
              "target in the workspace", f"captured {_fmt(mi['captured'])} at "
              f"{_fmt(mi['time_to_capture_s'], 1)} s, final {mi['final_distance_m']:.2f} m, "
              f"rapid approach {mi['rapid_approach_s']:.0f} s, max |y_e| {mi['cross_track_max_m']:.2f} m",
              mi["captured"] and not mi["hull_overlap"] and mi["rapid_approach_s"] > 0.0),
        Claim("Section 5.2: final distance within 1.13 m (< 2.13 m maximum salvage distance)", "< 1.13 m",
              f"{ex['final_distance_m']:.2f} m, captured {_fmt(ex['captured'])} (simulated, estimated "
              "hydrodynamics, tuned gains)", ex["captured"] and ex["final_distance_m"] <= 1.13),
    ]

    rows = ["| scenario | paper | final distance (m) | min distance (m) | captured | time to capture (s) "
            "| final heading (rad) | hull overlap | final phase |", "|---|---|---|---|---|---|---|---|---|"]
    for name in SCENARIOS:
        s = outcome.summaries[name]
        paper = ", ".join(f"{k} {v}" for k, v in PAPER[name].items()) or "-"
        rows.append(f"| {name} | {paper} | {s['final_distance_m']:.2f} | {s['min_distance_m']:.2f} | "
                    f"{_fmt(s['captured'])} | {_fmt(s['time_to_capture_s'], 1)} | "
                    f"{s['final_heading_rad']:.3f} | {_fmt(s['hull_overlap'])} | {s['phase_final']} |")
    outcome.tables_md.append("\n".join(rows))

    # Perception noise: the controller only sees bearing and range; noise and drop-outs.
    noise_rows = ["| scenario | seed | final distance (m) | min distance (m) | captured | hull overlap |",
                  "|---|---|---|---|---|---|"]
    all_ok = True
    for name in SCENARIOS:
        for seed in NOISE_SEEDS:
            s = run_scenario(_noisy(name), rng_seed=seed).summary
            ok = s["captured"] and not s["hull_overlap"]
            all_ok &= ok
            noise_rows.append(f"| {name} | {seed} | {s['final_distance_m']:.2f} | "
                              f"{s['min_distance_m']:.2f} | {_fmt(s['captured'])} | "
                              f"{_fmt(s['hull_overlap'])} |")
    outcome.tables_md.append(
        f"Perception noise (bearing {NOISE['bearing_std_rad']} rad, range {NOISE['range_std_m']} m, "
        f"{NOISE['dropout_probability']:.0%} drop-outs):\n\n" + "\n".join(noise_rows))
    outcome.claims.append(Claim("Robust to perception noise (extension)", "-",
                                f"captured without hull contact in all {len(SCENARIOS) * len(NOISE_SEEDS)} "
                                "noisy runs" if all_ok else "not in every noisy run", all_ok))

    outcome.notes.append(
        "Decisions behind these runs are documented in `salvage/` (module docstrings): key-point "
        "aim point and signed distance error of the moving-target law, thrust feed-forward and "
        "reference slew in terminal tracking, early brake on the predicted stopping distance, "
        "water-frame guidance of a drifting target, keep-out, estimator. The experiment uses the "
        "'paper-experiment' preset (estimated hydrodynamics) and gains tuned for it by "
        "`experiments.target.tune_experiment_gains` (the packaged study with the boat swapped; "
        "tests/test_target_scenarios.py re-runs it and checks the shipped gains are its best).")
    return outcome


EXPERIMENTS = [Experiment("target", "Terminal tracking and STT mission", run_target_experiments, cost=9.0)]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 2 and argv[0] == "--tune-experiment-gains":
        result = tune_experiment_gains(Path(argv[1]))
        print(f"best J_c {result.best.j_c:.3f}: {result.best.gains}")
        return 0
    print("usage: python -m usv_salvage.experiments.target --tune-experiment-gains OUT_DIR")
    return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
