"""`compare SCENARIO`: the same path scenario under each guidance law (Tables 3-4, Figs. 14-15)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from usv_salvage.cli_commands.options import positive_float
from usv_salvage.progress import progress_bar


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run a path scenario under each guidance law and tabulate "
                       "the cross-track error beside the paper's Tables 3-4")
    p.add_argument("scenario", help="built-in name (path-interpolated, path-dubins) or a .toml file")
    p.add_argument("--laws", default=None, help="comma-separated laws (default: los,ilos,aeclos,alos,plos)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/compare-NAME)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="override the scenario duration (s)")
    p.add_argument("--gains", type=Path, default=None, help="controller gains file (as written by `tune`)")
    p.add_argument("--defaults", type=Path, default=None,
                   help="guidance defaults file (as written by python -m usv_salvage.guidance.fairness)")
    p.add_argument("--no-plot", action="store_true", help="skip the comparison figure")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.errors import ParameterError
    from usv_salvage.experiments.paths import (
        PAPER_TABLES,
        STAT_KEYS,
        compare_laws,
        parse_laws,
        reductions,
    )
    from usv_salvage.guidance import LAW_LABELS
    from usv_salvage.scenarios import load_gains_file, load_scenario

    scenario = load_scenario(args.scenario)
    if args.gains is not None:
        scenario = scenario.with_gains(load_gains_file(args.gains))
    if args.duration is not None:
        if not args.duration > 0.0:
            raise ParameterError("--duration", args.duration, "a duration > 0 s", "compare")
        scenario = dataclasses.replace(scenario, duration_s=float(args.duration))
        from usv_salvage.scenarios.base import check_common

        check_common(scenario)
    if args.defaults is not None:
        scenario = scenario.with_value("guidance", "defaults_file", str(args.defaults.resolve()))
    laws = parse_laws(args.laws)
    out = args.out if args.out is not None else Path("out") / f"compare-{scenario.name}"
    out.mkdir(parents=True, exist_ok=True)
    n_total = len(laws) * int(round(scenario.duration_s / scenario.dt_control_s))
    with progress_bar(n_total, f"compare {scenario.name}", disable=args.json) as bar:
        runs = compare_laws(scenario, laws, progress=bar.callback)

    paper = PAPER_TABLES.get(scenario.name, {})
    result: dict = {"scenario": scenario.name, "laws": {}}
    for law, run in runs.items():
        s = run.summary
        result["laws"][law] = {k: s[k] for k in (*STAT_KEYS, "reached_end", "time_to_end_s",
                                                  "stats_window_s")}
        run.result.to_csv(out / f"{law}.csv")
    if paper:
        result["paper"] = {"table": paper["table"], "laws": {
            law: dict(zip(STAT_KEYS[:3], v, strict=True)) for law, v in paper["laws"].items()}}
    if not args.no_plot:
        from usv_salvage.plots.common import save
        from usv_salvage.plots.paths import plot_path_comparison

        fig = plot_path_comparison({k: r.result for k, r in runs.items()},
                                   paper_figure=paper.get("figure", ""))
        result["figure"] = str(save(fig, out / "comparison.png"))
    (out / "summary.json").write_text(json.dumps(result, indent=2, default=str))
    if args.json:
        print_json(result)
        return 0
    print(f"{scenario.name}: cross-track error from t = 0 until the path end is reached "
          f"(mean and std of |y_e|, RMSE of y_e, max |y_e|; metres)")
    ref = f"  | paper {paper['table']}: mean    std   RMSE" if paper else ""
    print(f"{'law':<24}{'mean':>8}{'std':>8}{'RMSE':>8}{'max':>8}  end(s){ref}")
    for law, run in runs.items():
        s = run.summary
        end = f"{s['time_to_end_s']:6.1f}" if s["time_to_end_s"] is not None else "  none"
        line = (f"{LAW_LABELS.get(law, law):<24}{s['cte_mean_m']:8.3f}{s['cte_std_m']:8.3f}"
                f"{s['cte_rmse_m']:8.3f}{s['cte_max_m']:8.3f}  {end}")
        if paper:
            pv = paper["laws"].get(law)
            line += "  | " + (" ".join(f"{v:6.3f}" for v in pv) if pv else "  (not in the paper)")
        print(line)
    if "plos" in runs and len(runs) > 1:
        ours = {law: tuple(r.summary[k] for k in STAT_KEYS[:3]) for law, r in runs.items()}
        print("PLOS reduction vs each law (mean / std / RMSE; positive = PLOS lower), ours | paper:")
        paper_red = reductions(paper["laws"]) if paper else {}
        for law, red in reductions(ours).items():
            txt = " / ".join(f"{v:+6.1f}%" for v in red)
            pr = paper_red.get(law)
            ptxt = " / ".join(f"{v:+6.1f}%" for v in pr) if pr else "-"
            print(f"  {LAW_LABELS.get(law, law):<24}{txt}   | {ptxt}")
    if "figure" in result:
        print(f"figure: {result['figure']}")
    return 0
