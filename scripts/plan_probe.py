"""Probe the planner of one campaign run at given times: the chosen policy's predicted minimum
clearance against the best of a dense candidate grid, and the same rollout at finer steps.

    python scripts/plan_probe.py DIR RUN_INDEX T1 [T2 ...]

DIR is a `usv-salvage montecarlo --out DIR` folder. The run is re-run alone through the compiled
mission loop up to each time T (its stored seed and inputs), then the planner's rollout kernel
is called on the controller's state there for the chosen policy and for a grid of goal policies
(72 goal headings x 4 hold distances x 5 along offsets) and hold escapes (72 headings x 4
speeds). A contact the dense grid avoids is a candidate-set question; one it cannot avoid is
the state's. This is how the stand-off goals of docs/decisions.md ("Astern where the model
diverges") were found.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from usv_salvage.batch.mission import mission_loop
from usv_salvage.campaign.engine import load_definition, run_inputs
from usv_salvage.salvage.mission import kernels as K
from usv_salvage.salvage.mission import layout as LY
from usv_salvage.scenarios.base import KIND_HANDLERS


def _state_at(sc, sim_seed: int, t_s: float):
    handler = KIND_HANDLERS[sc.kind]
    system, env = handler.build(sc), handler.environment(sc)
    dt = float(sc.dt_control_s)
    n = int(round(t_s / dt)) + 1
    system.reset()
    st, txy = np.empty((n, 6)), np.empty((n, 2))
    n_cmd, n_act, outs, rej = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, LY.N_OUT)), np.empty(n)
    mission_loop(system.cs, system.q, system.p, sc.vessel.as_array(), sc.initial_state.as_array(),
                 n, dt, sc.plant.substeps(dt), env.packed_current(), env.target.packed(),
                 env.sensor.packed(), np.random.default_rng(sim_seed), st, txy, n_cmd, n_act, outs, rej)
    return system, st[-1], outs[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("run_index", type=int)
    ap.add_argument("times_s", type=float, nargs="+")
    args = ap.parse_args()
    seed, ranges, fn = load_definition(args.dir)
    _, sample, sim_seed = run_inputs(seed, args.run_index, ranges)
    sc = fn.variant(dict(sample))
    for t_s in args.times_s:
        system, (x, y, psi, u, v, r), out = _state_at(sc, sim_seed, t_s)
        cs, q, p = system.cs, system.q, system.p
        xt, yt = cs[LY.CS_KX], cs[LY.CS_KY]
        sig = K.kf_position_std(cs)
        common = (x, y, psi, u, v, r, cs[LY.CS_NL], cs[LY.CS_NR], cs[LY.CS_R_REF], xt, yt,
                  out[LY.OUT_TVX], out[LY.OUT_TVY], cs[LY.CS_OBS_WX], cs[LY.CS_OBS_WY],
                  q[LY.Q_RT] + q[LY.Q_UNC_SIGMAS] * sig, sig, K.kf_velocity_std(cs))

        def roll(kind, psi_g, d, a, u_cap, qq=q, common=common, p=p):
            return K.rollout(kind, psi_g, d, a, u_cap, *common, qq, p, K.BIG, 0.0)

        chosen = (cs[LY.CS_TH_KIND], cs[LY.CS_TH_PSI], cs[LY.CS_TH_D], cs[LY.CS_TH_A], cs[LY.CS_TH_U])
        d_star, length = q[LY.Q_DSTAR], q[LY.Q_L]
        best_goal, best_hold = (-math.inf, None), (-math.inf, None)
        for k in range(72):
            psi_g = -math.pi + k * math.pi / 36.0
            for d in (d_star, d_star + 1.0, d_star + 2.0, d_star + 4.0):
                for a in (-length, -0.5 * length, 0.0, 0.5 * length, length):
                    c = roll(K.KIND_GOAL, psi_g, d, a, q[LY.Q_U_APP])[1]
                    if c > best_goal[0]:
                        best_goal = (c, (round(psi_g, 2), round(d, 2), round(a, 2)))
            for u_cap in (-q[LY.Q_U_REV], 0.0, 0.5 * q[LY.Q_U_ESC], q[LY.Q_U_ESC]):
                c = roll(K.KIND_HOLD, psi_g, 0.0, 0.0, u_cap)[1]
                if c > best_hold[0]:
                    best_hold = (c, (round(psi_g, 2), round(u_cap, 3)))
        xb, yb = K.body_offset(x, y, psi, xt, yt)
        fine = []
        for steps in (40, 170, 400):
            qq = q.copy()
            qq[LY.Q_NSTEPS] = steps
            fine.append(f"{steps}: {roll(*chosen, qq=qq)[1]:.2f}")
        print(f"t={t_s:.1f} s  u={u:.2f} v={v:.2f} r={r:.2f} target body ({xb:.2f}, {yb:.2f}) m  "
              f"c_req={q[LY.Q_C_REQ]:.2f} m\n  chosen {np.round(chosen, 2).tolist()}: min clearance "
              f"{roll(*chosen)[1]:.2f} m (rollout steps {', '.join(fine)})\n  best goal "
              f"{best_goal[0]:.2f} m {best_goal[1]}  best hold {best_hold[0]:.2f} m {best_hold[1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
