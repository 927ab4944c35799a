"""Re-run runs of a campaign with derived settings replaced: a quick test of a setting before a
full campaign.

    python scripts/override_runs.py DIR [--first N] [--start K] [--contacts | --failed]
                                    [--set NAME=VALUE ...] [--workers 2]

DIR is a `usv-salvage montecarlo --out DIR` folder. Each run is re-run alone (its stored inputs
and seed, the compiled mission loop) with the predictive controller's derived values NAME
(`salvage.mission.layout.Q_NAMES`, e.g. `obs_water_tau_s`, `w_position`, `horizon_s`) set to
VALUE. The captured and contact-run counts are printed beside the stored campaign's counts
for the same runs. Runs chosen by their outcome (--contacts, --failed) regress to the mean
under any change at all, so compare on --first N.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import pandas as pd

OVERRIDES: dict[str, float] = {}


def _patch(overrides: dict[str, float]) -> None:
    import usv_salvage.salvage.mission.controller as controller
    from usv_salvage.salvage.mission.layout import Q_NAMES
    from usv_salvage.salvage.mission.settings import DerivedSettings

    unknown = sorted(set(overrides) - set(Q_NAMES))
    if unknown:
        raise SystemExit(f"unknown derived setting {unknown[0]!r}: expected one of layout.Q_NAMES")
    if getattr(controller, "_overridden", None) == overrides:
        return
    derive = getattr(controller, "_derive_original", controller.derive)

    def derive_with_overrides(*args, **kwargs):
        d = derive(*args, **kwargs)
        return DerivedSettings({**d.values, **overrides}, d.figures, d.settings)

    controller._derive_original = derive
    controller.derive = derive_with_overrides
    controller._overridden = dict(overrides)


def _one(job: tuple[str, int, dict[str, float]]) -> tuple[int, bool, int, float]:
    folder, index, overrides = job
    _patch(overrides)
    from usv_salvage.batch.mission import run_mission_compiled
    from usv_salvage.campaign.engine import load_definition, run_inputs

    seed, ranges, fn = load_definition(folder)
    _seed, sample, sim_seed = run_inputs(seed, index, ranges)
    s = run_mission_compiled(fn.variant(dict(sample)), rng_seed=sim_seed).summary
    return index, bool(s["captured"]), int(s["hull_contacts"]), float(s["min_hull_clearance_m"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--first", type=int, default=0, help="this many runs from --start")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--contacts", action="store_true", help="the stored runs with a hull contact")
    ap.add_argument("--failed", action="store_true", help="the stored runs not captured")
    ap.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    overrides = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set {item!r}: expected NAME=VALUE")
        overrides[name] = float(value)
    _patch(overrides)  # unknown names fail here, before any run
    stored = pd.read_parquet(f"{args.dir}/runs.parquet").set_index("run_index")
    if args.contacts:
        index = stored.index[stored.hull_contacts > 0].tolist()
    elif args.failed:
        index = stored.index[~stored.captured.astype(bool)].tolist()
    else:
        index = list(range(args.start, args.start + (args.first or len(stored))))
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(_one, [(args.dir, i, overrides) for i in index], chunksize=4))
    base = stored.loc[index]
    print(f"{args.dir}, runs {len(rows)}, overrides {overrides or 'none'}")
    contact = int((base.hull_contacts > 0).sum())
    print(f"  stored:   captured {int(base.captured.sum())}, runs with contact {contact}")
    print(f"  re-run:   captured {sum(r[1] for r in rows)}, runs with contact {sum(r[2] > 0 for r in rows)}, "
          f"min clearance {min(r[3] for r in rows):.2f} m")


if __name__ == "__main__":
    main()
