"""`python -m usv_salvage.guidance.stability`: the open-loop yaw damping of a vessel and the
slowest lateral eigenvalues of the path-following loop about straight motion at several speeds
(guidance.linearise), e.g. why LOS with the paper's 13 m lookahead is unstable above ~2.5 m/s
with the printed model and Table 1 gains."""

from __future__ import annotations

import sys

import numpy as np

from usv_salvage.guidance.linearise import linearise_closed_loop, yaw_damping_1ps


def main(argv: list[str] | None = None) -> int:
    """Print the open-loop yaw damping and the closed loop's slowest lateral eigenvalues."""
    import argparse

    from usv_salvage.guidance import check_law_name, make_guidance
    from usv_salvage.params import TABLE1_GAINS, vessel_preset

    ap = argparse.ArgumentParser(prog="python -m usv_salvage.guidance.stability",
                                 description="eigenvalues of the path-following loop about straight motion")
    ap.add_argument("--vessel", default="paper-sim", help="vessel preset")
    ap.add_argument("--speeds", default="1,2,2.5,3,5", help="comma-separated speeds (m/s)")
    ap.add_argument("--laws", default="los,plos-adaptive", help="comma-separated laws")
    ap.add_argument("--lookahead", type=float, default=13.0,
                    help="lookahead of LOS, ILOS, ALOS and PLOS (m; default the paper's 13 m)")
    args = ap.parse_args(argv)
    vessel = vessel_preset(args.vessel)
    speeds = [float(s) for s in args.speeds.split(",") if s.strip()]
    laws = [check_law_name(s.strip(), "--laws") for s in args.laws.split(",") if s.strip()]
    print(f"{vessel.name}: open-loop yaw damping d r'/d r (1/s); "
          f"at 0 m/s {yaw_damping_1ps(vessel, 0.0):+.3f}")
    for u in speeds:
        print(f"  {u:4.1f} m/s: {yaw_damping_1ps(vessel, u):+8.3f}")
    print("closed loop (Table 1 gains, 0.1 s): slowest lateral eigenvalues (1/s)")
    for name in laws:
        kw = {"lookahead_m": args.lookahead} if name in ("los", "ilos", "alos", "plos") else {}
        for u in speeds:
            law = make_guidance(name, vessel, TABLE1_GAINS, **kw)
            res = linearise_closed_loop(law, vessel, TABLE1_GAINS, u)
            lat = res.lateral_eigenvalues_1ps
            lat = lat[np.argsort(-lat.real)][:3]
            txt = "  ".join(f"{z.real:+.4f}{z.imag:+.4f}j" for z in lat)
            tag = f"{name}" + (f" ({args.lookahead:g} m)" if kw else "")
            print(f"  {tag:<18s} {u:4.1f} m/s  {'stable  ' if res.stable else 'UNSTABLE'}  {txt}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
