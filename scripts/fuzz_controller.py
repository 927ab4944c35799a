"""Fuzz a salvage controller's `update` with random good and bad inputs; print the counts.

    python scripts/fuzz_controller.py [--calls 100000] [--seed 0] [--vessel paper-sim]
                                      [--controller predictive|paper] [--json]
    make fuzz          # both controllers, paper-sim and small-boat

`--controller`: "predictive" (`PredictiveSalvageController`, the default `SalvageController`) or
"paper" (`PaperSalvageController`, the published STT); both share the input contract of
`salvage.inputs`, so the harness and its counts are the same for both.

Each episode drives one controller in closed loop with the package's vessel model towards a
drifting target (so every phase is visited) and, at random, replaces what it is given with a bad
input: NaN, infinities, values past the plausibility bounds, huge integers, strings, bools, None,
objects without the fields or whose fields raise, float32 / numpy integers / Fractions (which are
*good*), repeated, backwards, stalled and 5e-324 s time stamps, bad explicit dt_s and bearing
frames, perception blackouts of 5-25 s (so TARGET_LOST is visited). Own-state values drawn
anywhere inside the bounds (a position 9e6 m away, 40 m/s, 8 rad/s) are good inputs too and must
be handled.

Counted, and the "must" of issue 10:
- exceptions other than MeasurementError (must be 0), by type;
- outputs with a non-finite value or a propeller command beyond +-n_max (must be 0);
- broken instances (must be 0): a good call (its time stamp follows the documented clock rules)
  that raises, or an episode whose final 50 good closed-loop calls do not all succeed;
- kernels compiled inside `update` after construction (must be 0);
- MeasurementErrors raised for bad inputs that were in fact good (must be 0), and bad inputs
  accepted (must be 0): the harness knows which of its inputs are bad.
Exit code 0 if every "must" holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from usv_salvage import _jit
from usv_salvage.boat import load_boat
from usv_salvage.errors import MeasurementError
from usv_salvage.limits import StateLimits
from usv_salvage.model import actuate_propeller, advance_state
from usv_salvage.salvage import (
    MissionSettings,
    PaperSalvageController,
    PredictiveSalvageController,
    SalvageController,
    SalvageParams,
)
from usv_salvage.types import VesselState, real_value

NAV_FIELDS = ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")


@dataclass
class Nav:
    x_m: object
    y_m: object
    psi_rad: object
    u_mps: object
    v_mps: object
    r_radps: object


class Raises:
    """A navigation object whose fields raise when read."""

    def __getattr__(self, name):
        raise RuntimeError(f"sensor driver crashed reading {name}")


class Fuzzer:
    def __init__(self, vessel_name: str, seed: int, controller: str) -> None:
        # The boat preset: its vessel, gains and [salvage] settings (workspace radius).
        cfg = load_boat(vessel_name)
        self.vessel, self.gains, self.salvage = cfg.vessel, cfg.gains, dict(cfg.salvage)
        self.salvage.pop("controller", None)
        self.kind = controller
        self.p = self.vessel.as_array()
        self.lim = StateLimits.for_vessel(self.vessel)
        self.rng = np.random.default_rng(seed)
        self.counts: Counter[str] = Counter()
        self.other: Counter[str] = Counter()
        self.phases: Counter[str] = Counter()
        self.examples: dict[str, str] = {}

    # --- the controllers -------------------------------------------------------------------

    def make(self, vary: bool = True):
        """A fresh controller of the chosen kind; `vary`: random settings that change which
        code paths run (rapid approach or not, water model; a limited field of view)."""
        r = self.rng
        if self.kind == "paper":
            extra = ({"rapid_approach_enabled": bool(r.random() < 0.8),
                      "water_velocity_model": "target_drift" if r.random() < 0.7 else "none"}
                     if vary else {})
            return PaperSalvageController(self.vessel, SalvageParams(**{**self.salvage, **extra}), self.gains)
        extra = {}
        if vary and r.random() < 0.3:
            extra = {"sensor_fov_rad": float(r.uniform(1.0, 3.0))}
        return PredictiveSalvageController(self.vessel, MissionSettings(**{**self.salvage, **extra}))

    def far_m(self, ctrl) -> float:
        """A distance from which every phase is visited (past the rapid-resume distance)."""
        if isinstance(ctrl, PaperSalvageController):
            return 1.5 * ctrl.params.rapid_resume_m(self.vessel)
        return 1.5 * ctrl.derived["resume_distance_m"]

    # --- bad values -------------------------------------------------------------------------

    def bad_number(self, bound: float) -> object:
        r = self.rng
        choice = r.integers(0, 10)
        return [math.nan, math.inf, -math.inf, 1e300 * (1 if r.random() < 0.5 else -1),
                bound * (1.0 + 1e-6 + r.random()), "1.0", True, None, 10**400, np.float64(np.nan)][choice]

    def good_number(self, value: float) -> object:
        kind = self.rng.integers(0, 6)
        if kind == 0:
            return np.float32(value)
        if kind == 1 and float(value).is_integer() and abs(value) < 1e15:
            return np.int64(int(value))
        if kind == 2:
            return Fraction(value).limit_denominator(10**6) if abs(value) < 1e6 else value
        return float(value)

    def random_nav(self) -> VesselState:
        """A state anywhere inside the plausibility bounds (a good, if odd, input)."""
        r, lim = self.rng, self.lim
        speed = lim.speed_mps * r.random() ** 2
        ang = r.uniform(-math.pi, math.pi)
        return VesselState(r.uniform(-1, 1) * lim.position_m * r.random() ** 4,
                           r.uniform(-1, 1) * lim.position_m * r.random() ** 4,
                           r.uniform(-1, 1) * lim.angle_rad * r.random() ** 6,
                           speed * math.cos(ang), speed * math.sin(ang),
                           r.uniform(-1, 1) * lim.yaw_rate_radps * r.random() ** 2)

    # --- one episode ------------------------------------------------------------------------

    def episode(self, ctrl, calls: int) -> int:
        """Run `calls` update calls; returns how many were made."""
        r = self.rng
        p, vessel = self.p, self.vessel
        n_max = vessel.n_max_rps
        far = self.far_m(ctrl) * r.uniform(0.2, 1.5)
        ang = r.uniform(-math.pi, math.pi)
        target = np.array([far * math.cos(ang), far * math.sin(ang)])
        cur = r.uniform(-0.3, 0.3, 2)
        state = np.array([0.0, 0.0, r.uniform(-math.pi, math.pi), 0.0, 0.0, 0.0])
        n_l = n_r = 0.0
        base = None          # the stamp the next interval is measured from (documented clock)
        t = r.uniform(-1e4, 1e4) if r.random() < 0.3 else 0.0
        dt = ctrl.clock.nominal_dt_s
        made = 0
        blackout = 0          # calls left of a perception blackout (longer than lost_timeout_s)
        for _ in range(calls):
            t_call = t + dt
            kwargs: dict = {}
            bad_reason = ""
            # --- time
            u = r.random()
            if u < 0.02:
                t_call = base if base is not None else t_call   # repeated stamp
                bad_reason = "repeated stamp" if base is not None else ""
            elif u < 0.03:
                t_call = (base if base is not None else t) + 5e-324
                bad_reason = "5e-324 step" if base is not None else ""
            elif u < 0.05:
                t_call = t - r.uniform(1.0, 1e5)                # backwards: rebase
                bad_reason = "backwards" if base is not None else ""
            elif u < 0.06:
                t_call = t + r.uniform(2.0, 100.0)              # stall: rebase
                bad_reason = "stall" if base is not None else ""
            elif u < 0.07:
                t_call = self.bad_number(1e10)
                bad_reason = "bad t_s"
            elif u < 0.08:
                bad = self.bad_number(1.0)
                kwargs["dt_s"] = bad if bad is not None and r.random() < 0.6 else \
                    [0.0, -0.1, 5e-324, 2.0][r.integers(0, 4)]
                bad_reason = "bad dt_s"
            elif u < 0.10:
                kwargs["dt_s"] = self.good_number(dt)
            elif u < 0.11:
                t_call = self.good_number(t_call)
                # The stamp as sent: float32 has 0.25 s resolution at 2e6 s, so a rounded stamp
                # can fall before the previous one or too close to it; judged as sent.
                tf = _as_float(t_call)
                if base is not None and not (ctrl.clock.min_dt_s <= tf - base <= ctrl.clock.max_dt_s):
                    bad_reason = "stamp rounded off the clock rules"
            # --- frame
            if r.random() < 0.01:
                kwargs["bearing_frame"] = [None, 3, "BODY", "ned", b"body"][r.integers(0, 5)]
                if kwargs["bearing_frame"] is not None:
                    bad_reason = bad_reason or "bad frame"
            # --- own navigation
            nav_true = VesselState.from_array(state)
            v = r.random()
            nav: object = nav_true
            if v < 0.05:
                fields = [getattr(nav_true, f) for f in NAV_FIELDS]
                i = int(r.integers(0, 6))
                bound = self.lim.bound(NAV_FIELDS[i])[0]
                fields[i] = self.bad_number(bound)
                nav = Nav(*fields)
                bad_reason = bad_reason or f"bad nav.{NAV_FIELDS[i]}"
            elif v < 0.06:
                nav = [Raises(), object(), None, (1.0, 2.0), "nav"][r.integers(0, 5)]
                bad_reason = bad_reason or "bad nav object"
            elif v < 0.09:
                nav = self.random_nav()
            elif v < 0.12:
                nav = Nav(*(self.good_number(getattr(nav_true, f)) for f in NAV_FIELDS))
            # --- observation
            xt, yt = target
            b = math.atan2(yt - state[1], xt - state[0])
            rg = math.hypot(xt - state[0], yt - state[1])
            w = r.random()
            if blackout == 0 and r.random() < 0.002:
                blackout = int(r.integers(50, 250))
            if blackout:
                blackout -= 1
                w = 0.0
            obs_bad = 0.05 <= w < 0.12
            if w < 0.05:
                obs = (None, None)
            elif w < 0.10:
                which = r.integers(0, 3)
                obs = (self.bad_number(1e4) if which != 1 else b,
                       self.bad_number(2e4) if which != 0 else rg)
            elif w < 0.12:
                obs = (b, None) if r.random() < 0.5 else (None, rg)
            elif w < 0.14:
                obs = (r.uniform(-math.pi, math.pi), r.uniform(0.0, 500.0))   # an outlier
            elif w < 0.16:
                obs = (np.float32(b), np.float32(rg))
            else:
                obs = (b, rg)
            if obs[0] is None and obs[1] is None:
                obs_bad = False          # both missing: "not seen", not a rejection
            frame = kwargs.get("bearing_frame")
            if frame in ("body", "body_cw") and obs[0] is not None and isinstance(obs[0], float):
                obs = (obs[0] - state[2] if frame == "body" else state[2] - obs[0], obs[1])
            made += 1
            self.counts["calls"] += 1
            try:
                out = ctrl.update(t_call, nav, obs[0], obs[1], **kwargs)
            except MeasurementError as exc:
                self.counts["measurement_errors"] += 1
                if not bad_reason:
                    self.counts["good_input_rejected"] += 1
                    self.examples.setdefault("good_input_rejected", f"{exc!r}: t_s={t_call!r} base={base!r} "
                                             f"{kwargs} nav={nav!r}")
                # The documented clock: a backwards or stalled stamp re-bases it (a bad frame is
                # rejected before the clock is looked at; an explicit dt_s never re-bases).
                tf = _as_float(t_call)
                frame_ok = kwargs.get("bearing_frame") in (None, "global", "body", "body_cw")
                if (base is not None and tf is not None and math.isfinite(tf) and abs(tf) <= 1e10
                        and frame_ok and "dt_s" not in kwargs
                        and (tf < base or tf - base > ctrl.clock.max_dt_s)):
                    base = t = tf
                continue
            except Exception as exc:  # noqa: BLE001 - what the fuzz counts
                name = type(exc).__name__
                self.other[name] += 1
                self.examples.setdefault(name, f"{exc!r} (input: {bad_reason or 'good'}; t_s={t_call!r}, "
                                         f"nav={nav!r}, obs={obs!r}, {kwargs}, phase "
                                         f"{getattr(ctrl.phase, 'value', ctrl.phase)})")
                if not bad_reason:
                    self.counts["broken_good_calls"] += 1
                continue
            if bad_reason:
                self.counts["bad_input_accepted"] += 1
                self.examples.setdefault("bad_input_accepted", bad_reason)
            self.counts["accepted"] += 1
            self.phases[out.phase] += 1
            self.check_output(out, n_max)
            if obs_bad and out.diagnostics["obs_rejected"] != 1.0:
                self.counts["bad_observation_fused"] += 1
                self.examples.setdefault("bad_observation_fused", f"obs={obs!r} {kwargs}")
            tf = _as_float(t_call)
            step = (_as_float(kwargs["dt_s"]) if kwargs.get("dt_s") is not None
                    else (tf - base if base is not None else ctrl.clock.nominal_dt_s))
            base = t = tf
            n_l = actuate_propeller(out.propellers.n_left_rps, n_l, p, step)
            n_r = actuate_propeller(out.propellers.n_right_rps, n_r, p, step)
            advance_state(state, n_l, n_r, p, cur[0], cur[1], step, 5, state)
            target += cur * step
            if (not np.all(np.isfinite(state)) or np.any(np.abs(state[3:5]) > 0.9 * self.lim.speed_mps)
                    or abs(state[5]) > 0.9 * self.lim.yaw_rate_radps):
                state[:] = 0.0          # the model itself diverged (fed absurd commands? counted)
                self.counts["plant_restarts"] += 1
        return made

    def probe(self, ctrl) -> bool:
        """50 good closed-loop calls after the episode: all must succeed."""
        state = np.zeros(6)
        last = ctrl.clock.stamp_prev_s
        dt = ctrl.clock.nominal_dt_s
        t0 = (last if last is not None else 0.0) + dt
        try:
            for k in range(50):
                out = ctrl.update(t0 + k * dt, VesselState.from_array(state), 0.5, 30.0)
                self.check_output(out, self.vessel.n_max_rps)
        except Exception as exc:  # noqa: BLE001
            self.examples.setdefault("broken_instance", repr(exc))
            return False
        return True

    def check_output(self, out, n_max: float) -> None:
        vals = [out.propellers.n_left_rps, out.propellers.n_right_rps, out.psi_d_rad, out.u_d_mps,
                *out.diagnostics.values()]
        if not all(math.isfinite(float(v)) for v in vals):
            self.counts["nonfinite_outputs"] += 1
        if abs(out.propellers.n_left_rps) > n_max + 1e-9 or abs(out.propellers.n_right_rps) > n_max + 1e-9:
            self.counts["out_of_limit_commands"] += 1


def _as_float(value) -> float | None:
    return real_value(value)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--episode", type=int, default=2_000, help="calls per controller instance")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--vessel", default="paper-sim")
    default = "predictive" if SalvageController is PredictiveSalvageController else "paper"
    ap.add_argument("--controller", choices=("predictive", "paper"), default=default,
                    help=f"which salvage controller (default: the default SalvageController, {default})")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    fz = Fuzzer(args.vessel, args.seed, args.controller)
    t0 = time.perf_counter()
    fz.make(vary=False)          # the construction warms up (compiles or loads every kernel)
    construct_s = time.perf_counter() - t0
    before = _jit.compiled_signatures()
    instances = broken = 0
    t0 = time.perf_counter()
    while fz.counts["calls"] < args.calls:
        ctrl = fz.make()
        instances += 1
        fz.episode(ctrl, min(args.episode, args.calls - fz.counts["calls"]))
        broken += not fz.probe(ctrl)
    wall = time.perf_counter() - t0
    after = _jit.compiled_signatures()
    compiled = {k: after[k] - before.get(k, 0) for k in after if after[k] != before.get(k, 0)}
    res = {
        "calls": fz.counts["calls"], "instances": instances, "accepted": fz.counts["accepted"],
        "measurement_errors": fz.counts["measurement_errors"],
        "other_exceptions": sum(fz.other.values()), "other_exceptions_by_type": dict(fz.other),
        "nonfinite_outputs": fz.counts["nonfinite_outputs"],
        "out_of_limit_commands": fz.counts["out_of_limit_commands"],
        "broken_instances": broken + fz.counts["broken_good_calls"],
        "good_input_rejected": fz.counts["good_input_rejected"],
        "bad_input_accepted": fz.counts["bad_input_accepted"],
        "bad_observation_fused": fz.counts["bad_observation_fused"],
        "kernels_compiled_in_update": sum(compiled.values()), "compiled": compiled,
        "plant_restarts": fz.counts["plant_restarts"],
        "accepted_calls_by_phase": dict(fz.phases),
        "construction_s": construct_s, "wall_s": wall, "examples": fz.examples,
        "seed": args.seed, "vessel": args.vessel, "controller": args.controller,
    }
    must = ("other_exceptions", "nonfinite_outputs", "out_of_limit_commands", "broken_instances",
            "kernels_compiled_in_update", "good_input_rejected", "bad_input_accepted",
            "bad_observation_fused")
    ok = all(res[k] == 0 for k in must)
    if args.json:
        print(json.dumps(res, indent=2, default=str))
    else:
        for k, v in res.items():
            if k not in ("examples", "compiled", "other_exceptions_by_type") or v:
                print(f"{k:>28}: {v}")
        print("fuzz: " + ("OK: every count that must be 0 is 0" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
