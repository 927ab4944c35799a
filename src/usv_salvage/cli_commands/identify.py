"""`trials`, `identify`, `onboard`: from a trial on the water to a verified boat.toml."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "trials", help="write the trial plan to run on the water (propeller commands at 10 Hz)",
        description="Write PLAN.csv (time_s,n_left_rps,n_right_rps at 10 Hz, left = port, within "
        "+-N) and PLAN.manoeuvres.csv (what each part is for). Run it in open water with an "
        "operator ready to take over, and log the boat (see README, 'Your own boat').")
    p.add_argument("--n-max-rps", type=float, required=True, help="propeller speed limit N [r/s]")
    p.add_argument("--out", type=Path, default=Path("plan.csv"), help="plan file (default plan.csv)")
    p.add_argument("--hold-s", type=float, default=10.0,
                   help="hold time of each step (default 10 s; about 3 x the time the boat takes "
                   "to reach speed)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random ('mixed') parts")
    p.add_argument("--json", action="store_true", help="print a summary as one JSON object")
    p.set_defaults(func=cmd_trials)

    p = sub.add_parser(
        "identify", help="fit the general vessel model to a trial log",
        description="Grey-box identification (multiple-shooting least squares, SciPy) of the "
        "general 3-DOF model from a trial log (time_s,x_m,y_m,heading_rad,u_mps,v_mps,r_radps,"
        "n_left_rps,n_right_rps; optional n_left_cmd_rps,n_right_cmd_rps). Writes VESSEL.toml "
        "([vessel] and [identification]) and a figure of measured against simulated motion. A "
        "log that cannot identify a parameter is refused, naming the missing manoeuvre.")
    _identify_args(p)
    p.add_argument("--out", type=Path, default=Path("vessel.toml"), help="vessel file (default vessel.toml)")
    p.add_argument("--name", default="identified", help="name of the vessel")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser(
        "onboard", help="one command from a trial log to a verified boat: identify, tune, verify",
        description="Identify the boat from LOG, compute its capabilities, tune its gains on the "
        "identified model (boat-relative study), verify the mission controller on Monte Carlo "
        "missions with noise and current, and write DIR/boat.toml and DIR/report.md.")
    _identify_args(p)
    p.add_argument("--workspace-radius-m", type=float, required=True,
                   help="reach of the salvage arm on the starboard side [m]")
    p.add_argument("--out", type=Path, required=True, help="output directory DIR")
    p.add_argument("--name", default=None, help="name of the boat (default: DIR's name)")
    p.add_argument("--tune-evaluations", type=int, default=60, help="tuning evaluations (default 60)")
    p.add_argument("--verify-runs", type=int, default=100,
                   help="verification missions (default 100; 0 = skip)")
    p.add_argument("--seed", type=int, default=0, help="seed of the tuning study and the campaign")
    p.add_argument("--workers", type=int, default=None,
                   help="campaign worker processes (default: number of CPUs; 0 = in this process)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_onboard)


def _identify_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, help="trial log (CSV)")
    p.add_argument("--length-m", type=float, required=True, help="hull length [m]")
    p.add_argument("--beam-m", type=float, required=True, help="hull beam [m]")
    p.add_argument("--n-max-rps", type=float, default=None,
                   help="propeller speed limit [r/s] (identify: default the largest in the log)")
    p.add_argument("--surge-mass-kg", type=float, default=None,
                   help="surge mass incl. added mass, the scale of the model (default: estimated "
                   "from the hull, 20 kg/m^3 x L^2 x B; motion does not depend on it)")
    p.add_argument("--prop-half-spacing-m", type=float, default=None,
                   help="lateral lever arm of each propeller (default 0.35 x beam)")
    p.add_argument("--holdout-fraction", type=float, default=0.3,
                   help="last fraction of the log held out for validation (default 0.3)")
    p.add_argument("--fix", action="append", default=None, metavar="NAME=VALUE",
                   help="set a model parameter by hand instead of fitting it (repeatable), e.g. "
                   "k_astern_ns2=0.2 for a boat whose log has no reverse")


def cmd_trials(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.identify import trial_plan

    plan = trial_plan(args.n_max_rps, hold_s=args.hold_s, seed=args.seed)
    path, table = plan.write(args.out)
    summary = {"plan": str(path), "manoeuvres": str(table), "duration_s": plan.duration_s,
               "rows": len(plan.time_s), "n_max_rps": plan.n_max_rps,
               "validation_start_s": plan.validation_start_s,
               "segments": [s.__dict__ for s in plan.segments]}
    if args.json:
        print_json(summary)
        return 0
    print(f"trial plan: {path} ({plan.duration_s / 60.0:.1f} min at 10 Hz, propellers within "
          f"+-{plan.n_max_rps:g} r/s, left = port); manoeuvres: {table}")
    for s in plan.segments:
        print(f"  {s.start_s:7.1f} - {s.end_s:7.1f} s  {s.part:<14} {s.manoeuvre:<15} {s.description}")
    print("Run it in open water (about 200 m clear around), an operator ready to take over at any "
          "moment; log time_s,x_m,y_m,heading_rad,u_mps,v_mps,r_radps,n_left_rps,n_right_rps (and the "
          "commands n_left_cmd_rps,n_right_cmd_rps) at 5 Hz or more.")
    return 0


def _run_identify(args: argparse.Namespace, name: str):
    from usv_salvage.identify import identify, parse_fix, read_trial_log

    log = read_trial_log(args.log)
    result = identify(log, length_m=args.length_m, beam_m=args.beam_m, n_max_rps=args.n_max_rps,
                      surge_mass_kg=args.surge_mass_kg, prop_half_spacing_m=args.prop_half_spacing_m,
                      holdout_fraction=args.holdout_fraction, fixed=parse_fix(args.fix), name=name)
    return log, result


def cmd_identify(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.identify import write_vessel_file

    log, result = _run_identify(args, args.name)
    path = write_vessel_file(result, args.out)
    summary = result.summary()
    summary["vessel_file"] = str(path)
    summary["parameters"] = {k: p.to_dict() for k, p in result.parameters.items()}
    if not args.no_plot:
        from usv_salvage.plots.common import save
        from usv_salvage.plots.identify import plot_identification

        summary["figure"] = str(save(plot_identification(result, log), path.with_suffix(".png")))
    if args.json:
        print_json(summary)
        return 0
    v = result.validation
    print(f"identified '{result.vessel.name}' from {log.source} ({len(log)} rows, "
          f"{result.stats['wall_s']:.1f} s): {path}")
    print(f"  held-out NRMSE (from t = {v.start_s:.1f} s): u {v.nrmse['u_mps']:.3f}, "
          f"v {v.nrmse['v_mps']:.3f}, r {v.nrmse['r_radps']:.3f}")
    for name, p in result.parameters.items():
        print(f"  {name:<18} {p.value:12.5g} +- {p.std_error:.2g}")
    if "figure" in summary:
        print(f"  figure: {summary['figure']}")
    return 0


def cmd_onboard(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.identify import parse_fix
    from usv_salvage.onboard import OnboardSettings, onboard
    from usv_salvage.onboard_report import write_onboard_report

    if args.n_max_rps is None:
        from usv_salvage.errors import ParameterError

        raise ParameterError("n_max_rps", None, "the propeller speed limit (--n-max-rps N)", "onboard")
    settings = OnboardSettings(
        length_m=args.length_m, beam_m=args.beam_m, workspace_radius_m=args.workspace_radius_m,
        n_max_rps=args.n_max_rps, name=args.name or args.out.resolve().name,
        surge_mass_kg=args.surge_mass_kg, prop_half_spacing_m=args.prop_half_spacing_m,
        holdout_fraction=args.holdout_fraction, fixed=parse_fix(args.fix),
        tune_evaluations=args.tune_evaluations, verify_runs=args.verify_runs, tune_seed=args.seed,
        verify_seed=args.seed, workers=args.workers)

    def say(msg: str) -> None:
        sys.stderr.write(f"onboard: {msg} ...\n")

    result = onboard(args.log, args.out, settings, say=say, progress=not args.json)
    paths = write_onboard_report(result)
    summary = result.summary()
    summary["report"] = str(paths["report"])
    if args.json:
        print_json(summary)
        return 0
    v = summary["validation_nrmse"]
    c = summary["capabilities"]
    print(f"boat '{result.boat.name}': {summary['boat']}, report {paths['report']}")
    print(f"  held-out NRMSE u {v['u']:.3f}, v {v['v']:.3f}, r {v['r']:.3f}")
    print(f"  top speed {c['top_speed_mps']:.3g} m/s, stopping {c['stopping_distance_m']:.3g} m, spin "
          f"{c['spin_rate_radps']:.3g} rad/s, turning radius {c['min_turn_radius_m']:.3g} m")
    print(f"  tuned J_c {summary['tune_j_best']:.4g}" + (f"; at a bound: {summary['gains_at_bounds']}"
                                                         if summary["gains_at_bounds"] else ""))
    if summary["verify"] is not None:
        vf = summary["verify"]
        print(f"  verification: {vf['captured']}/{vf['runs']} captured ({vf['success_rate']:.1%}), hull "
              f"contacts {vf.get('hull_contacts', 'n/a')}")
    print(f"  wall time {summary['wall_s']['total']:.0f} s")
    return 0
