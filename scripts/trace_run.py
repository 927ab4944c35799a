"""Trace one run of a campaign: the truth against the predictive controller's own estimates.

    python scripts/trace_run.py DIR RUN_INDEX [--every 10] [--from-s 0] [--csv OUT.csv]

DIR is a `usv-salvage montecarlo --out DIR` folder; the run is re-run alone (its stored seed and
inputs, the compiled mission loop) and printed every `--every` periods: phase, the true hull
clearance to the target disc and the controller's estimate of it, the planner's predicted
minimum clearance, the target's estimation error against the reported position standard
deviation, the true and estimated target velocity, the water estimate's error, the boat's
velocities and propeller speeds. This is how the gust and target-filter findings of
docs/decisions.md ("Safe capture") were traced.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from usv_salvage.batch.mission import run_mission_compiled
from usv_salvage.campaign.engine import load_definition, run_inputs
from usv_salvage.salvage import body_offset
from usv_salvage.salvage.mission.kernels import hull_disc_clearance


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("run_index", type=int)
    ap.add_argument("--every", type=int, default=10, help="print every N control periods")
    ap.add_argument("--from-s", type=float, default=0.0, help="start printing at this time")
    ap.add_argument("--csv", help="also write every period to this CSV")
    args = ap.parse_args()

    seed, ranges, fn = load_definition(args.dir)
    _, sample, sim_seed = run_inputs(seed, args.run_index, ranges)
    sc = fn.variant(dict(sample))
    run = run_mission_compiled(sc, rng_seed=sim_seed)
    r, d = run.result, run.result.diagnostics
    print({k: run.summary.get(k) for k in ("captured", "hull_contacts", "min_hull_clearance_m",
                                           "first_capture_s", "final_distance_m")})
    t, st = r.time_s, r.states
    tx, ty = r.target_xy_m[:, 0], r.target_xy_m[:, 1]
    env, ves = sc.environment, sc.vessel
    radius = float(sc.section("target").number("radius_m", 0.3, positive=True))
    water = np.array([env.current_at(float(tt)) for tt in t])
    cols = {
        "t_s": t, "phase": d["phase_code"],
        "clearance_m": np.array([hull_disc_clearance(*body_offset(*s[:3], x, y), ves.length_m, ves.beam_m,
                                                     radius)
                                 for s, x, y in zip(st, tx, ty, strict=True)]),
        "clearance_est_m": d["hull_clearance_est_m"], "plan_min_clearance_m": d["plan_min_clearance_m"],
        "est_error_m": np.hypot(d["target_x_est_m"] - tx, d["target_y_est_m"] - ty),
        "est_std_m": d["target_position_std_m"],
        "target_vx_mps": np.gradient(tx, t), "target_vy_mps": np.gradient(ty, t),
        "target_vx_est_mps": d["target_vx_est_mps"], "target_vy_est_mps": d["target_vy_est_mps"],
        "water_err_x_mps": d["water_x_est_mps"] - water[:, 0],
        "water_err_y_mps": d["water_y_est_mps"] - water[:, 1],
        "u_mps": st[:, 3], "v_mps": st[:, 4], "r_radps": st[:, 5],
        "n_left_rps": r.n_act_rps[:, 0], "n_right_rps": r.n_act_rps[:, 1],
    }
    names = list(cols)
    print(" ".join(f"{n:>11.11s}" for n in names))
    for i in range(0, len(t), max(args.every, 1)):
        if t[i] >= args.from_s:
            print(" ".join(f"{cols[n][i]:11.3f}" for n in names))
    if args.csv:
        import pandas as pd

        pd.DataFrame(cols).to_csv(args.csv, index=False)
    return 0 if all(math.isfinite(float(v)) for v in cols["clearance_m"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
