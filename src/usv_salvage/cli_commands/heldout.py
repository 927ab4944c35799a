"""`heldout`: the six guidance laws on held-out paths none of them was tuned or designed on
(guidance.heldout): CSV, summary JSON, figure, and the table the README quotes."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from usv_salvage.progress import progress_bar


def register(sub: argparse._SubParsersAction) -> None:
    from usv_salvage.guidance.heldout import DEFAULT_PATHS_PER_FAMILY, DEFAULT_SEED

    p = sub.add_parser("heldout", help="compare the guidance laws on held-out paths (splines, Dubins, "
                       "straight+arc; 2 and 5 m/s; on and 30 m off the path; still water and current)")
    p.add_argument("--out", type=Path, default=Path("out/heldout"), help="output folder")
    p.add_argument("--paths", type=int, default=DEFAULT_PATHS_PER_FAMILY, help="paths per family")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help="seed of the held-out paths")
    p.add_argument("--laws", default=None, help="comma-separated laws (default: all six)")
    p.add_argument("--defaults", type=Path, default=None,
                   help="guidance defaults file (as written by python -m usv_salvage.guidance.fairness)")
    p.add_argument("--workers", type=int, default=1, help="threads running cases")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_heldout)


def cmd_heldout(args: argparse.Namespace) -> int:
    from usv_salvage.errors import ParameterError
    from usv_salvage.guidance import LAW_NAMES, check_law_name
    from usv_salvage.guidance.defaults import read_defaults_file
    from usv_salvage.guidance.heldout import (
        OURS,
        format_table,
        heldout_cases,
        run_heldout,
        summarise,
        write_csv,
    )

    if args.paths < 1:
        raise ParameterError("--paths", args.paths, "at least 1 path per family", "heldout")
    if args.workers < 1:
        raise ParameterError("--workers", args.workers, "at least 1 worker", "heldout")
    names = LAW_NAMES if args.laws is None else [s.strip() for s in args.laws.split(",") if s.strip()]
    laws = [check_law_name(s, "--laws") for s in names]
    if not laws:
        raise ParameterError("--laws", args.laws, "at least one law name", "heldout")
    defaults = read_defaults_file(args.defaults) if args.defaults is not None else None
    cases = heldout_cases(args.paths, args.seed)
    t0 = time.perf_counter()
    with progress_bar(len(cases) * len(laws), "held-out", disable=args.quiet) as bar:
        rows = run_heldout(laws, cases, defaults, args.workers, progress=bar.callback)
    summary = summarise(rows, laws)
    summary["command"] = " ".join(["usv-salvage heldout --paths", str(args.paths), "--seed", str(args.seed)]
                                  + (["--defaults", str(args.defaults)] if args.defaults else []))
    summary["runtime_s"] = round(time.perf_counter() - t0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "heldout.csv", rows)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    table = format_table(summary, laws)
    (args.out / "table.md").write_text(table + "\n")
    if not args.no_plot:
        from usv_salvage.plots.common import save
        from usv_salvage.plots.heldout import plot_heldout

        save(plot_heldout(rows, laws), args.out / "heldout.png")
    print(table)
    if OURS in laws:
        print(f"{OURS}: lowest RMSE in {summary['wins'][OURS]} of {summary['cases']} cases "
              f"({100 * summary['ours_lowest_fraction']:.1f}%), RMSE / best other law: median "
              f"{summary['ours_ratio_median']:.3f}, max {summary['ours_ratio_max']:.3f}")
    print("every run reached the path end" if summary["all_reached_end"] else
          f"runs not reaching the end: {', '.join(summary['not_reaching_end'])}")
    print(f"wrote {args.out}/heldout.csv, summary.json, table.md ({summary['runtime_s']} s)")
    return 0
