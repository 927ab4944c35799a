"""Section 4.2.1: the heading and speed controller at 1 m/s (Fig. 12) and 0 m/s (Fig. 13)."""

from __future__ import annotations

from pathlib import Path

from usv_salvage.experiments import Claim, Experiment, ExperimentOutcome
from usv_salvage.scenarios import load_scenario, run_scenario


def run_controller_experiments(out_dir: Path) -> ExperimentOutcome:
    outcome = ExperimentOutcome("Heading and speed controller (section 4.2.1, Figs. 12-13)")
    for name, fig in (("controller-1ms", "Fig. 12"), ("controller-0ms", "Fig. 13")):
        run = run_scenario(load_scenario(name))
        s = run.summary
        outcome.summaries[name] = s
        run.result.plot(out_dir / f"{name}.png", title=f"{name} (cf. {fig})")
        outcome.figures.append(out_dir / f"{name}.png")
        run.result.to_csv(out_dir / f"{name}.csv")
        if name == "controller-1ms":
            outcome.claims += [
                Claim(f"{fig}: heading error bounded while tracking sin(0.01 t) at 1 m/s",
                      "bounded (fluctuates around 0)",
                      f"max |psi~| = {s['heading_error_max_rad']:.3f} rad (t >= 100 s)",
                      s["heading_error_max_rad"] < 0.15),
                Claim(f"{fig}c: speed accelerates from 0 to 1 m/s", "1 m/s",
                      f"{s['speed_final_mps']:.3f} m/s", abs(s["speed_final_mps"] - 1.0) < 0.05),
                Claim(f"{fig}b: sum of propeller speeds stays constant", "constant",
                      f"std(n_l + n_r) = {s['propeller_sum_std_rps']:.3f} r/s",
                      s["propeller_sum_std_rps"] < 0.5),
                Claim(f"{fig}b: propellers turn 'around 5 r/s'", "~5 r/s",
                      f"{sum(s['propeller_final_rps']) / 2:.2f} r/s (thrust = drag at 1 m/s "
                      "with the printed parameters gives ~3.3 r/s; not tuned to match)",
                      abs(sum(s["propeller_final_rps"]) / 2 - 5.0) < 1.0),
            ]
        else:
            outcome.claims += [
                Claim(f"{fig}: heading error bounded at u_d = 0, larger than at 1 m/s",
                      "bounded, larger amplitude",
                      f"max |psi~| = {s['heading_error_max_rad']:.3f} rad",
                      s["heading_error_max_rad"] < 0.25
                      and s["heading_error_max_rad"]
                      > outcome.summaries["controller-1ms"]["heading_error_max_rad"]),
                Claim(f"{fig}b: propellers turn at equal speed in opposite directions",
                      "opposite", f"final {s['propeller_final_rps'][0]:.3f} / "
                      f"{s['propeller_final_rps'][1]:.3f} r/s", s["propellers_opposite"]),
                Claim(f"{fig}c: speed stays at zero", "0 m/s",
                      f"{s['speed_final_mps']:.4f} m/s", abs(s["speed_final_mps"]) < 0.05),
            ]
    return outcome


EXPERIMENTS = [Experiment("controller", "Heading and speed controller", run_controller_experiments, cost=1.0)]
