"""`tune`: Bayesian tuning of the heading and speed controller (section 3.3.2)."""

from __future__ import annotations

import argparse
from pathlib import Path

from usv_salvage.cli_commands.options import whole
from usv_salvage.progress import progress_bar


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune", help="tune the heading/speed controller gains by Bayesian optimisation (GP + EI)",
        description="Minimise J_c (eq. 24) on a step manoeuvre over the six PID gains with a Gaussian "
        "process (squared-exponential kernel) and Expected Improvement. Writes gains.toml (usable "
        "with `run --gains` or `[controller] gains_file`), history.csv, convergence.png, "
        "step_responses.png and summary.json.")
    p.add_argument("--scenario", "--config", dest="config", type=Path, default=None, metavar="FILE",
                   help="tuning file (TOML; copy usv_salvage/data/tuning.toml, the default)")
    p.add_argument("--evaluations", type=whole(1), default=None,
                   help="maximum number of evaluations (default: the file's, 60)")
    p.add_argument("--seed", type=whole(0), default=None, help="random seed (default: the file's, 0)")
    p.add_argument("--workers", type=whole(1), default=1,
                   help="evaluate this many points per round in a local process pool (default 1: "
                   "in-process); results depend on (seed, workers), not on completion order")
    p.add_argument("--out", type=Path, default=Path("out/tune"), help="output folder (default out/tune)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.set_defaults(func=cmd_tune)


def cmd_tune(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.tuning import load_tuning_config, tune, write_study

    config = load_tuning_config(args.config)
    total = config.optimizer.evaluations if args.evaluations is None else args.evaluations
    with progress_bar(max(total, 0), "tune", disable=False) as bar:
        def progress(done: int, n_max: int, j_best: float) -> None:
            bar.update(1)
            bar.set_postfix(J_best=f"{j_best:.4g}")

        result = tune(config, evaluations=args.evaluations, seed=args.seed, workers=args.workers,
                      progress=progress)
    paths = write_study(result, args.out)
    if not args.no_plot:
        paths.update(_figures(result, args.out))
    summary = result.summary()
    summary["files"] = {k: str(v) for k, v in paths.items()}
    if args.json:
        print_json(summary)
        return 0
    m = config.manoeuvre
    print(f"J_c (eq. 24) on the tuning manoeuvre (speed step {m.speed_step_mps:g} m/s, heading step "
          f"{m.heading_step_rad:g} rad, {config.source}):")
    print(f"  starting gains : {result.j_initial:10.3f}")
    print(f"  Table 1 gains  : {result.j_table1:10.3f}")
    print(f"  tuned gains    : {result.j_best:10.3f}   (evaluation {result.best.index} of "
          f"{len(result.evaluations)}, seed {result.seed}, {result.wall_s:.1f} s; {result.stopped_reason})")
    print("  best gains     : " + ", ".join(f"{k} = {v:.4g}" for k, v in summary["best_gains"].items()))
    for key, path in paths.items():
        print(f"  {key:>15}: {path}")
    return 0


def _figures(result, out: Path) -> dict[str, Path]:
    from usv_salvage.params import TABLE1_GAINS
    from usv_salvage.plots.common import save
    from usv_salvage.plots.tuning import plot_convergence, plot_responses
    from usv_salvage.tuning import simulate_manoeuvre

    cfg = result.config
    runs = {label: simulate_manoeuvre(cfg.vessel, cfg.manoeuvre, g) for label, g in
            (("starting gains", result.initial.gains), ("Table 1 gains", TABLE1_GAINS),
             ("tuned gains", result.best.gains))}
    return {
        "convergence": save(plot_convergence(result), out / "convergence.png"),
        "step_responses": save(plot_responses(runs, "Tuning manoeuvre: starting, Table 1 and tuned gains"),
                               out / "step_responses.png"),
    }
