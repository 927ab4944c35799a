"""The must-show of issue 9, in full: for each independent plant (2 m and 5 m), its noisy log of
the `trials` plan goes through `onboard` (nothing set by hand beyond the onboard arguments), and
then 200 randomised missions run on the independent plant itself with the onboarded boat.

    make mustshow                       # = PYTHONPATH=tests python -m plants.mustshow
    PYTHONPATH=tests .venv/bin/python -m plants.mustshow --runs 200 --plants cat-2m --workers 2

Writes OUT/<plant>/{trial.csv, boat/ (onboard's DIR), independent/ (the campaign)} and
OUT/summary.json, and prints one line per plant.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from pathlib import Path

import numpy as np

from plants.independent import PLANT_SPECS, make_plant, trial_log

# What a user knows from the data sheet: hull length and beam, the arm's reach, the propeller limit.
ONBOARD_ARGS = {"cat-2m": {"length_m": 2.0, "beam_m": 1.08, "workspace_radius_m": 1.5},
                "mono-5m": {"length_m": 5.0, "beam_m": 2.0, "workspace_radius_m": 3.0}}


def run_plant(name: str, out: Path, runs: int, workers: int | None, seed: int, verify_runs: int) -> dict:
    from usv_salvage.campaign import load_ranges, run_campaign
    from usv_salvage.campaign.runners import MissionRun
    from usv_salvage.cli import main
    from usv_salvage.identify import trial_log_from_columns, trial_plan

    spec = PLANT_SPECS[name]
    out.mkdir(parents=True, exist_ok=True)
    plan = trial_plan(spec.n_max_rps)
    plan.write(out / "plan.csv")
    cols = trial_log(make_plant(name), plan.commands, 0.1, np.random.default_rng(seed))
    log = trial_log_from_columns(cols, name).write_csv(out / "trial.csv")
    a = ONBOARD_ARGS[name]
    boat = out / "boat"
    argv = ["onboard", str(log), "--length-m", str(a["length_m"]), "--beam-m", str(a["beam_m"]),
            "--workspace-radius-m", str(a["workspace_radius_m"]), "--n-max-rps", str(spec.n_max_rps),
            "--out", str(boat), "--verify-runs", str(verify_runs), "--json"]
    if workers is not None:
        argv += ["--workers", str(workers)]
    t0 = time.perf_counter()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv)
    if code != 0:
        raise SystemExit(f"onboard failed for {name} (exit {code})")
    onboard = json.loads(buf.getvalue())
    onboard_s = time.perf_counter() - t0
    ranges = load_ranges(boat / "verify" / "ranges.toml")
    run_fn = MissionRun(ranges.scenario, ranges.duration_s, ranges.drift_with_current,
                        boat=str(boat.resolve()), plant="plants:make_plant", plant_args=[name])
    t0 = time.perf_counter()
    camp = run_campaign(runs, seed=seed, out_dir=out / "independent", ranges=ranges, run_fn=run_fn,
                        workers=workers, progress=True)
    s = camp.summary
    return {
        "plant": name, "onboard_args": {**a, "n_max_rps": spec.n_max_rps},
        "validation_nrmse": onboard["validation_nrmse"], "capabilities": onboard["capabilities"],
        "tune_j_best": onboard["tune_j_best"], "gains_at_bounds": onboard["gains_at_bounds"],
        "verify_identified_model": onboard["verify"], "onboard_wall_s": onboard_s,
        "onboard_stage_wall_s": onboard["wall_s"],
        "independent": {"runs": s["runs"], "captured": s["captured"], "success_rate": s["success_rate"],
                        "success_rate_ci95": s["success_rate_ci95"],
                        "hull_contacts": s.get("hull_contacts", s.get("hull_overlap_runs")),
                        "hull_contacts_source": ("hull_contacts" if "hull_contacts" in s
                                                 else "hull_overlap_runs"),
                        "failed_runs": s["failed_runs"], "failures_by_cause": s["failures_by_cause"],
                        "scenario": ranges.scenario, "wall_s": time.perf_counter() - t0},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="plants.mustshow", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/mustshow"))
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--verify-runs", type=int, default=100, help="onboard's verification campaign")
    ap.add_argument("--plants", default=",".join(sorted(PLANT_SPECS)))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    results = []
    for name in args.plants.split(","):
        r = run_plant(name, args.out / name, args.runs, args.workers, args.seed, args.verify_runs)
        results.append(r)
        ind = r["independent"]
        v = r["validation_nrmse"]
        print(f"{name}: held-out NRMSE u {v['u']:.3f} v {v['v']:.3f} r {v['r']:.3f}; onboard "
              f"{r['onboard_wall_s']:.0f} s; verify (identified model) "
              f"{r['verify_identified_model']['success_rate']:.1%}; independent plant {ind['captured']}/"
              f"{ind['runs']} captured ({ind['success_rate']:.1%}), hull contacts {ind['hull_contacts']} "
              f"({ind['scenario']} scenario)")
        sys.stdout.flush()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(results, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
