"""`usv-salvage bench`: speed and memory figures on this machine (see usv_salvage.bench)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="measure control-cycle latency, throughput and memory")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--no-reproduce", action="store_true",
                   help="skip timing `reproduce` (the slowest part)")
    p.add_argument("--cold-start", action="store_true",
                   help="only the cold start of each salvage controller (predictive on 'rescue', "
                   "the paper's STT on 'mission'): update latency over the 4,000-cycle mission in "
                   "a fresh process with an empty Numba cache, beside the same run warm")
    p.add_argument("--out", type=Path, default=None, help="also write bench.json here")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from usv_salvage.bench import format_table, run_bench
    from usv_salvage.cli import print_json

    res = run_bench(include_reproduce=not args.no_reproduce,
                    progress=lambda m: sys.stderr.write(f"bench: {m} ...\n"),
                    cold_start_only=args.cold_start)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench.json").write_text(json.dumps(res, indent=2, default=str))
    if args.json:
        print_json(res)
    else:
        print(format_table(res))
    return 0
