"""Section 3.3.2: Bayesian tuning of the heading and speed controller, and what the tuned gains do.

A study of `evaluations` evaluations from the deliberately poor starting gains of
data/tuning.toml; then Table 1 and the tuned gains side by side on the tuning manoeuvre and on the
Fig. 12 / Fig. 13 scenarios (controller-1ms, controller-0ms).
"""

from __future__ import annotations

import time
from pathlib import Path

from usv_salvage.experiments import Claim, Experiment, ExperimentOutcome
from usv_salvage.params import GAIN_NAMES, TABLE1_GAINS
from usv_salvage.plots.common import save
from usv_salvage.plots.tuning import plot_convergence, plot_responses
from usv_salvage.scenarios import load_scenario, run_scenario
from usv_salvage.tuning import (
    evaluate_gains,
    load_tuning_config,
    simulate_manoeuvre,
    tune,
    write_study,
)


def run_tuning_experiment(out_dir: Path, evaluations: int = 40, seed: int = 0) -> ExperimentOutcome:
    outcome = ExperimentOutcome("Bayesian tuning of the heading and speed controller (section 3.3.2)")
    study_dir = Path(out_dir) / "tuning"
    config = load_tuning_config()
    t0 = time.perf_counter()
    result = tune(config, evaluations=evaluations, seed=seed)
    study_s = time.perf_counter() - t0
    write_study(result, study_dir)
    summary = result.summary()
    outcome.summaries["study"] = summary

    outcome.figures.append(save(plot_convergence(result), study_dir / "convergence.png"))
    sets = {"starting gains": result.initial.gains, "Table 1 gains": TABLE1_GAINS,
            "tuned gains": result.best.gains}
    runs = {label: simulate_manoeuvre(config.vessel, config.manoeuvre, g) for label, g in sets.items()}
    outcome.figures.append(save(plot_responses(runs, "Tuning manoeuvre: starting, Table 1 and tuned gains"),
                                study_dir / "step_responses.png"))

    rows = []
    scen: dict[str, dict[str, dict]] = {}
    for label in ("Table 1 gains", "tuned gains"):
        gains = sets[label]
        obj = evaluate_gains(config, gains)
        scen[label] = {}
        fig_runs = {}
        for name in ("controller-1ms", "controller-0ms"):
            run = run_scenario(load_scenario(name).with_gains(gains))
            scen[label][name] = run.summary
            fig_runs[name] = run.result
        outcome.summaries[label] = {"objective": obj.to_dict(), **scen[label]}
        s1, s0 = scen[label]["controller-1ms"], scen[label]["controller-0ms"]
        rows.append(f"| {label} | {obj.j_c:.2f} | {obj.t_reach_s:.1f} | {obj.rise_time_speed_s:.2f} | "
                    f"{obj.rise_time_heading_s:.2f} | {s1['heading_error_max_rad']:.4f} | "
                    f"{s1['heading_error_rms_rad']:.4f} | {s1['speed_final_mps']:.3f} | "
                    f"{s1['propeller_sum_std_rps']:.3f} | {s0['heading_error_max_rad']:.4f} |")
        scen[label]["_runs"] = fig_runs  # type: ignore[assignment]
    for name, fig in (("controller-1ms", "Fig. 12"), ("controller-0ms", "Fig. 13")):
        fig_runs = {label: scen[label]["_runs"][name] for label in ("Table 1 gains", "tuned gains")}
        outcome.figures.append(save(plot_responses(fig_runs, f"{name} (cf. {fig}): Table 1 vs tuned gains"),
                                    study_dir / f"{name}-table1-vs-tuned.png"))
    for label in scen:
        scen[label].pop("_runs")

    gains_row = " | ".join(f"{k} = {v:.4g}" for k, v in summary["best_gains"].items())
    outcome.tables_md.append(
        "| gains | J_c | T_c (s) | tau_u (s) | tau_psi (s) | 1 m/s: max abs(psi~) (rad) "
        "| 1 m/s: rms psi~ (rad) | 1 m/s: final u (m/s) | 1 m/s: std(n_l + n_r) (r/s) "
        "| 0 m/s: max abs(psi~) (rad) |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n" + "\n".join(rows))
    outcome.tables_md.append(
        "| | " + " | ".join(GAIN_NAMES) + " |\n|---|" + "---|" * len(GAIN_NAMES) + "\n"
        + "| Table 1 | " + " | ".join(f"{v:.4g}" for v in TABLE1_GAINS.as_array()) + " |\n"
        + "| starting | " + " | ".join(f"{v:.4g}" for v in result.initial.gains.as_array()) + " |\n"
        + "| tuned | " + " | ".join(f"{v:.4g}" for v in result.best.gains.as_array()) + " |")

    j0, j1, jb = result.j_initial, result.j_table1, result.j_best
    tuned_1ms = scen["tuned gains"]["controller-1ms"]
    outcome.claims += [
        Claim("Sec. 3.3.2: Bayesian optimisation (GP, squared-exponential kernel, EI) tunes the six "
              "gains by minimising J_c", "Table 1 gains are its result",
              f"J_c {j0:.2f} (poor start) -> {jb:.2f} in {len(result.evaluations)} evaluations "
              f"(seed {seed}, {study_s:.1f} s); at least 50 % lower required",
              jb <= 0.5 * j0),
        Claim("Sec. 3.3.2 / Table 1: the gains Bayesian optimisation finds are at least as good on "
              "J_c as the paper's BO result", "Table 1 gains",
              f"tuned J_c {jb:.2f} vs Table 1 J_c {j1:.2f} on our manoeuvre", jb <= j1),
        Claim("Fig. 12 with the tuned gains: bounded heading error, speed reaches 1 m/s",
              "bounded; 1 m/s",
              f"max abs(psi~) = {tuned_1ms['heading_error_max_rad']:.4f} rad, final u = "
              f"{tuned_1ms['speed_final_mps']:.3f} m/s",
              tuned_1ms["heading_error_max_rad"] < 0.15 and abs(tuned_1ms["speed_final_mps"] - 1.0) < 0.05),
    ]
    outcome.notes.append(
        f"Tuned gains: {gains_row} (`{study_dir / 'gains.toml'}`, usable with `usv-salvage run NAME "
        f"--gains FILE`). Manoeuvre: from rest, speed step 0 -> {config.manoeuvre.speed_step_mps:g} m/s "
        f"and heading step {config.manoeuvre.heading_step_rad:g} rad, {config.manoeuvre.duration_cap_s:g} s; "
        "J_c = int_0^(T_c+5 s) (w1 abs(u~) + w2 abs(psi~)) dt + w3 tau_u + w4 tau_psi with w1 = 1 s/m, "
        "w2 = 2 /rad, w3 = w4 = 1 (every term in seconds), 10-90 % rise times, T_c = first entry of both "
        "signals into a 2 % band; runs that never reach, do not hold within 10 % over the last 10 s "
        "(limit cycles), saturate throughout or diverge get +1000. "
        f"{summary['penalised_evaluations']} of {len(result.evaluations)} evaluations were penalised. "
        "Several tuned gains end at their upper bounds (data/tuning.toml): on this noise-free model "
        "more gain keeps paying, and the bounds are what keeps the gains practical. The paper does not "
        "give its manoeuvre, weights or bounds, so Table 1 is not expected to be optimal for ours.")
    outcome.notes.append(f"Study: {summary['stopped_reason']}; GP kernel after the last fit: "
                         f"{summary['gp_kernel']}; wall time {study_s:.1f} s.")
    return outcome


EXPERIMENTS = [Experiment("tuning", "Bayesian controller tuning", run_tuning_experiment, cost=7.0)]
