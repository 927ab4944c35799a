"""`montecarlo`: randomised mission runs on a local process pool or a Dask cluster."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from usv_salvage.cli_commands.options import whole


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo campaign of randomised mission runs (resumable, replayable)",
        description="Randomised runs of the mission scenario (ranges: --ranges FILE, default the "
        "shipped data/montecarlo.toml). Results go to DIR/runs.parquet, DIR/summary.json and "
        "DIR/histograms.png; running again on the same DIR resumes (finished runs are skipped).",
    )
    p.add_argument("--runs", type=whole(1), default=100, help="number of runs (default 100)")
    p.add_argument("--seed", type=whole(0), default=0, help="campaign seed (default 0)")
    p.add_argument("--workers", type=whole(0), default=None,
                   help="local worker processes (default: number of CPUs; 0 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on Dask: a scheduler address (tcp://host:port), or 'local' for a "
                   "LocalCluster of --workers processes")
    p.add_argument("--ranges", type=Path, default=None, help="ranges file (TOML)")
    p.add_argument("--out", type=Path, default=Path("out/montecarlo"), help="results folder")
    p.add_argument("--chunk-size", type=whole(1), default=None, help="runs per task (default: auto)")
    p.add_argument("--replay", type=whole(0), default=None, metavar="RUN_INDEX",
                   help="re-run one run alone (campaign taken from --out if it holds one, else "
                   "--seed and --ranges) and print its row")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-plot", action="store_true", help="skip the histograms")
    p.set_defaults(func=cmd_montecarlo)


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from usv_salvage.campaign import replay, run_campaign
    from usv_salvage.campaign.engine import CampaignIncomplete
    from usv_salvage.cli import print_json

    if args.replay is not None:
        source = args.out if (args.out / "campaign.json").exists() else args.seed
        row = replay(source, args.replay, ranges=args.ranges if source == args.seed else None)
        if args.json:
            print_json(row)
        else:
            for key, value in row.items():
                print(f"{key:>24}: {value}")
        return 0 if row.get("matches_stored", True) else 1

    incomplete = None
    try:
        result = run_campaign(
            args.runs, seed=args.seed, out_dir=args.out, ranges=args.ranges, workers=args.workers,
            scheduler=args.scheduler, chunk_size=args.chunk_size, progress=not args.json,
        )
    except CampaignIncomplete as exc:   # runs lost to dead workers: report the rest, exit 1
        incomplete, result = exc, exc.result
    summary = dict(result.summary)
    summary["runs_table"] = str(result.runs_path)
    if not args.no_plot:
        from usv_salvage.campaign import load_definition
        from usv_salvage.plots.campaign import save_campaign_histograms

        run_fn = load_definition(args.out)[2]
        path = save_campaign_histograms(result.table, args.out / "histograms.png", summary,
                                        fallback_columns=getattr(run_fn, "outcome_keys", ()))
        summary["histograms"] = str(path)
    tmp = result.summary_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2))
    os.replace(tmp, result.summary_path)
    if incomplete is not None:
        sys.stderr.write(f"usv-salvage: {incomplete}\n")
    if args.json:
        print_json(summary)
        return 0 if incomplete is None else 1
    lo, hi = summary["success_rate_ci95"]
    print(f"{summary['runs']} runs: {summary['captured']} {summary.get('success_key', 'captured')} "
          f"({summary['success_rate']:.1%}, 95% CI {lo:.1%}-{hi:.1%}), "
          f"{summary['failed_runs']} failed; {summary['executed_runs']} run now, "
          f"{summary['resumed_runs']} resumed; {summary['wall_s']:.1f} s on {summary['executor']}")
    if summary["failures_by_cause"]:
        causes = ", ".join(f"{k} {v}" for k, v in summary["failures_by_cause"].items())
        print(f"not successful by cause: {causes}")
    print(f"results: {summary['runs_table']}, {result.summary_path}"
          + (f", {summary['histograms']}" if "histograms" in summary else ""))
    sys.stdout.flush()
    return 0 if incomplete is None else 1
