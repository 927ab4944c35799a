"""Repeat one SITL test and tabulate its figures: how the guided-output figures of
docs/decisions.md ("Guided output flies the published STT") were measured.

    python scripts/sitl_repeat.py [--runs 20] [--test guided] [--controller predictive|paper]
                                  [--load] [--out runs.csv]

Each run is `pytest tests/test_onwater_sitl.py -k TEST -s -p no:xdist` in its own process (root
and the SITL binary needed, as for the tests); its `SITL ...: {json}` line is parsed into one CSV
row with the pass/fail. `--load` keeps one core busy meanwhile, as a loaded CI machine does.
`--controller` sets USV_SALVAGE_SITL_CONTROLLER.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("run", "passed", "controller", "first_capture_s", "final_distance_m", "min_distance_m",
          "min_hull_clearance_m",
          "held_fraction_after_capture", "held_fraction_last_30s", "captured_at_end")


def one(test: str, env: dict[str, str], base: Path) -> dict:
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:xdist", "-p", "no:cacheprovider",
         str(ROOT / "tests" / "test_onwater_sitl.py"), "-k", test, f"--basetemp={base}"],
        capture_output=True, text=True, env=env, cwd=ROOT,
    )
    row = {"passed": r.returncode == 0}
    for line in r.stdout.splitlines():
        if line.startswith("SITL ") and ": {" in line:
            row.update(json.loads(line.split(": ", 1)[1]))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--test", default="guided", help="pytest -k expression (default: guided)")
    ap.add_argument("--controller", choices=("predictive", "paper"), default=None)
    ap.add_argument("--load", action="store_true", help="keep one core busy meanwhile")
    ap.add_argument("--out", type=Path, default=Path("sitl_runs.csv"))
    args = ap.parse_args()
    env = dict(os.environ)
    if args.controller:
        env["USV_SALVAGE_SITL_CONTROLLER"] = args.controller
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.load else None
    rows = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(args.runs):
                row = {"run": k, **one(args.test, env, Path(tmp) / f"run{k}")}
                rows.append(row)
                print(", ".join(f"{f} {row.get(f)}" for f in FIELDS), flush=True)
    finally:
        if hog is not None:
            hog.kill()
    with open(args.out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    passed = sum(r["passed"] for r in rows)
    closest = [r["min_distance_m"] for r in rows if r.get("min_distance_m") is not None]
    print(f"{passed} of {len(rows)} passed; closest approach "
          f"{min(closest, default=float('nan')):.2f}-{max(closest, default=float('nan')):.2f} m; "
          f"rows in {args.out}")


if __name__ == "__main__":
    main()
