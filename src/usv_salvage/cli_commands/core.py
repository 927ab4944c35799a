"""`scenarios`, `run`, `reproduce`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from usv_salvage.cli_commands.options import law_name, whole
from usv_salvage.progress import progress_bar

DEFAULT_SCENARIO = "mission"  # the full STT mission; falls back to the first built-in


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("run", help="run one scenario (built-in name or TOML file)")
    p.add_argument("scenario", nargs="?", default=None,
                   help=f"built-in name or path to a .toml file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/NAME)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--gains", type=Path, default=None, help="gains file (as written by `tune`)")
    p.add_argument("--guidance", type=law_name, default=None,
                   help="guidance law for path/mission scenarios")
    p.add_argument("--seed", type=whole(0), default=None, help="seed for sensor noise, if any")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("reproduce", help="run every paper experiment and write report.md")
    p.add_argument("--out", type=Path, default=Path("out/reproduce"))
    p.add_argument("--only", default=None, help="comma-separated experiment names")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--workers", type=whole(1), default=None,
                   help="processes to run experiments on (default: one per core; 1 = in-process)")
    p.set_defaults(func=cmd_reproduce)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from usv_salvage.scenarios import builtin_names, load_scenario

    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        sc = load_scenario(name)
        print(f"{name:<{width}}  [{sc.kind}] {sc.description}")
    return 0


def resolve_scenario(name: str | None):
    from usv_salvage.scenarios import builtin_names, load_scenario

    if name is None:
        names = builtin_names()
        name = DEFAULT_SCENARIO if DEFAULT_SCENARIO in names else names[0]
    return load_scenario(name)


def cmd_run(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.errors import OptionError
    from usv_salvage.scenarios import load_gains_file, run_scenario
    from usv_salvage.scenarios.base import KIND_HANDLERS, validate_scenario

    scenario = resolve_scenario(args.scenario)
    if args.gains is not None:
        scenario = scenario.with_gains(load_gains_file(args.gains))
    if args.guidance is not None:
        if "guidance" not in KIND_HANDLERS[scenario.kind].sections:
            raise OptionError("--guidance", args.guidance, f"a path or mission scenario (a "
                              f"{scenario.kind!r} scenario has no guidance law)")
        scenario = scenario.with_value("guidance", "law", args.guidance)
        validate_scenario(scenario)
    out = args.out if args.out is not None else Path("out") / scenario.name
    out.mkdir(parents=True, exist_ok=True)
    n_steps = int(round(scenario.duration_s / scenario.dt_control_s))
    with progress_bar(n_steps, f"run {scenario.name}", disable=args.json) as bar:
        run = run_scenario(scenario, progress=bar.callback, rng_seed=args.seed)
    run.result.to_csv(out / "timeseries.csv")
    run.result.to_parquet(out / "timeseries.parquet")
    summary = dict(run.summary)
    if not args.no_plot:
        run.result.plot(out / "figure.png")
        summary["figure"] = str(out / "figure.png")
    summary["timeseries"] = str(out / "timeseries.csv")
    summary["timeseries_parquet"] = str(out / "timeseries.parquet")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    if args.json:
        print_json(summary)
    else:
        for key, value in summary.items():
            print(f"{key:>28}: {value}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.report import reproduce

    only = args.only.split(",") if args.only else None

    def say(title: str) -> None:
        sys.stderr.write(f"reproduce: {title} ...\n")

    results = reproduce(args.out, only=only, progress=say, workers=args.workers)
    if args.json:
        print_json(results)
    else:
        print(f"{results['claims_holding']} of {results['claims_total']} claims hold; "
              f"report: {args.out / 'report.md'} ({results['wall_s']:.1f} s)")
        if results["failed_experiments"]:
            print(f"FAILED experiments: {', '.join(results['failed_experiments'])}")
    return 1 if results["failed_experiments"] else 0
