"""`mavlink` (the companion) and `replay` (a flight log at the desk)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

MAVLINK_EPILOG = """\
Controller: the one the boat's [salvage] names, as in every mission of the package: the
predictive mission controller (MissionSettings from the boat's [salvage]) or
controller = "paper" (the published STT with SalvageParams and the boat's gains);
--controller overrides the boat file. The flight log records which one ran, with its settings.
The predictive controller plans with its own inner loop and propeller commands: thrust is its
output. In guided mode ArduPilot's loops track a desired heading and speed, which is what the
published STT gives, so a boat whose [salvage] names no controller flies the STT there (SITL:
20 of 20 missions held; see the README's "On the water"). A boat that turns only with way on
sets guided_turn_speed_mps in its [autopilot] section.
Output modes:
  guided  GUIDED mode; SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED, type_mask 0x9C7) every period
          with the controller's desired heading as yaw and its desired speed as signed vx
          (vy = 0); ArduPilot's speed and heading controllers do the rest.
  thrust  MANUAL mode; RC_CHANNELS_OVERRIDE steering (ch1) and throttle (ch3) computed so that
          ArduPilot's skid-steer mixer drives servo 1 (left) and servo 3 (right) at
          PWM 1500 + 500 n / n_max (or the boat's [autopilot] calibration).
Failsafes (stop: zero speed and turn rate / neutral sticks, and say why): no autopilot HEARTBEAT
for 1.5 s; navigation older than 0.5 s; the target lost past the controller's timeout.
The operator changing the mode away releases control at once, for the rest of the run.
SIGINT/SIGTERM release the RC overrides (thrust) or send a stop (guided) and exit 0.
Target feed: one JSON object per UDP datagram, time_s = the sender's Unix time:
  {"time_s": T, "bearing_deg": B, "range_m": R}   (bearing clockwise from the bow)
  {"time_s": T, "lat_deg": LAT, "lon_deg": LON}
Identification trial (--trial PLAN.csv --log-csv LOG.csv, thrust mode, no target needed): plays
the plan's propeller commands (CSV time_s,n_left_rps,n_right_rps, from `usv-salvage trials`)
from the first engaged period, with the same failsafes and operator takeover, and writes the
log `usv-salvage identify` / `onboard` read (time_s,x_m,y_m,heading_rad,u_mps,v_mps,r_radps,
n_left_rps,n_right_rps,n_left_cmd_rps,n_right_cmd_rps; applied speeds from SERVO_OUTPUT_RAW).
The run ends when the plan is done or the operator takes over.
Thrust mode needs MOT_SLEWRATE 0 on the autopilot (the companion checks it and warns).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "mavlink",
        help="run the salvage controller on an ArduPilot boat over MAVLink",
        description="MAVLink companion: reads the autopilot's navigation and a target "
        "feed, runs the salvage controller at a fixed period, commands the autopilot.",
        epilog=MAVLINK_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="MAVLink connection as pymavlink names it: tcp:HOST:PORT (SITL: tcp:127.0.0.1:5760), "
        "udpin:0.0.0.0:14550, udpout:HOST:PORT, or a serial device /dev/ttyACM0,115200",
    )
    p.add_argument(
        "--boat",
        default=None,
        metavar="BOAT",
        help="boat preset (paper-sim, small-boat, ...) or a directory with boat.toml written by "
        "`usv-salvage onboard` (its optional [autopilot] section gives the thrust calibration); "
        "not needed for --trial with --n-max-rps",
    )
    p.add_argument(
        "--controller",
        choices=("predictive", "paper"),
        default=None,
        help="the salvage controller: predictive or paper (the published STT); default: the "
        "boat's [salvage] controller, and when it names none, paper for --output guided (ArduPilot "
        "tracks the STT's heading and speed) and predictive for thrust",
    )
    p.add_argument(
        "--autopilot",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="thrust calibration: a TOML file with an [autopilot] table (pwm_neutral_us, pwm_range_us "
        "or n_rps/pwm_us, servos, RC ranges; see README 'On the water'); replaces the boat's",
    )
    p.add_argument(
        "--n-max-rps",
        type=float,
        default=None,
        metavar="N",
        help="with --trial and no --boat: the propeller speed limit the plan and the calibration use",
    )
    p.add_argument(
        "--target",
        default=None,
        metavar="URL",
        help="target feed to listen on: udp:HOST:PORT, e.g. udp:127.0.0.1:14600 (required unless --trial)",
    )
    p.add_argument(
        "--output",
        choices=("guided", "thrust"),
        default=None,
        help="guided: heading + speed targets in GUIDED; thrust: RC overrides in MANUAL "
        "(default: guided; thrust with --trial)",
    )
    p.add_argument(
        "--trial",
        type=Path,
        default=None,
        metavar="PLAN.csv",
        help="play an identification trial plan (time_s,n_left_rps,n_right_rps) in thrust mode instead "
        "of the salvage controller; needs --log-csv",
    )
    p.add_argument(
        "--log-csv",
        type=Path,
        default=None,
        metavar="LOG.csv",
        help="with --trial: the identification log for `usv-salvage identify` / `onboard`",
    )
    p.add_argument(
        "--duration-s",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: run until SIGINT/SIGTERM)",
    )
    p.add_argument(
        "--log",
        type=Path,
        default=None,
        metavar="FILE",
        help="flight log (MCAP) of every period's inputs and outputs, for `usv-salvage replay`",
    )
    p.add_argument(
        "--arm",
        action="store_true",
        help="arm the vehicle once the mode is set (default: wait for the operator to arm)",
    )
    p.add_argument(
        "--rate-hz",
        type=float,
        default=10.0,
        metavar="HZ",
        help="control rate; missed deadlines are counted and reported (default: 10)",
    )
    p.add_argument(
        "--datum",
        default=None,
        metavar="LAT,LON",
        help="origin of the local east-north frame (default: the first position received); write "
        "--datum=LAT,LON when the latitude is negative",
    )
    p.add_argument(
        "--max-target-age-s",
        type=float,
        default=1.0,
        metavar="S",
        help="reject target observations older than this (default: 1.0)",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        metavar="N",
        help="simulators only: the autopilot's clock runs N times faster than real time "
        "(ArduPilot SITL --speedup N); every period and timeout is then in its seconds",
    )
    p.add_argument("--json", action="store_true", help="print the run summary as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no state-change lines on stderr")
    p.set_defaults(func=cmd_mavlink)

    p = sub.add_parser(
        "replay",
        help="re-run the controller on a flight log and draw the mission figure",
        description="Replays a flight log written by `usv-salvage mavlink --log`: rebuilds "
        "the companion from the log, runs it on every recorded period's inputs, checks that "
        "it reproduces the recorded outputs (commands, phase, diagnostics) exactly, and draws "
        "the mission figure.",
    )
    p.add_argument("log", type=Path, help="the MCAP flight log")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for figure.png and timeseries.csv (default: next to the log)",
    )
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=cmd_replay)


def cmd_mavlink(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.errors import ParameterError
    from usv_salvage.onwater import Companion, CompanionSettings, Datum, UdpTargetFeed, load_companion_boat
    from usv_salvage.onwater.boat import read_autopilot_file, trial_boat, with_autopilot
    from usv_salvage.onwater.trial import TrialPlan

    if args.trial is not None:
        if args.controller is not None:
            raise ParameterError("controller", args.controller, "no --controller with --trial (a trial "
                                 "plays its plan, no salvage controller)", "--trial")
        if args.log_csv is None:
            raise ParameterError("log-csv", None, "a file for the identification log (--log-csv LOG.csv)",
                                 "--trial")
        if args.output == "guided":
            raise ParameterError("output", "guided", "thrust (a trial commands the propellers)", "--trial")
        output = "thrust"
    else:
        if args.log_csv is not None:
            raise ParameterError("log-csv", str(args.log_csv), "only with --trial PLAN.csv", "mavlink")
        if args.target is None:
            raise ParameterError(
                "target", None, "a target feed udp:HOST:PORT (or --trial PLAN.csv)", "mavlink"
            )
        output = args.output or "guided"
    if args.boat is None:
        if args.trial is None or args.n_max_rps is None:
            raise ParameterError("boat", None, "a boat (--boat), or --trial with --n-max-rps", "mavlink")
        boat = trial_boat(args.n_max_rps)
    elif args.n_max_rps is not None:
        raise ParameterError("n-max-rps", args.n_max_rps, "only without --boat (the boat gives n_max)",
                             "mavlink")
    else:
        boat = load_companion_boat(args.boat, args.controller, output)
    if args.autopilot is not None:
        boat = with_autopilot(boat, read_autopilot_file(args.autopilot))
    trial = TrialPlan.from_csv(args.trial) if args.trial is not None else None
    feed = UdpTargetFeed(args.target, max_age_s=args.max_target_age_s) if args.target else None
    settings = CompanionSettings(output=output, arm=args.arm)
    say = None if args.quiet else (lambda m: sys.stderr.write(m + "\n"))
    comp = Companion(
        args.connect,
        boat,
        feed,
        settings,
        rate_hz=args.rate_hz,
        log_path=args.log,
        datum=Datum.parse(args.datum) if args.datum else None,
        time_scale=args.time_scale,
        say=say,
        trial=trial,
        trial_log_path=args.log_csv,
    )
    summary = comp.run(args.duration_s)
    if args.json:
        print_json(summary.to_dict())
    else:
        print(
            f"{summary.cycles} periods, {summary.missed_deadlines} missed deadlines "
            f"(max lateness {summary.max_lateness_s * 1000:.1f} ms), final state {summary.state}: "
            f"{summary.reason or 'controlling'}; stopped: {comp.stop_reason}"
        )
        if summary.log:
            print(f"log: {summary.log}")
        if summary.trial_log:
            print(f"identification log: {summary.trial_log} ({summary.trial_rows} rows, "
                  f"{summary.trial_rows_predicted} with predicted propeller speeds)")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from usv_salvage.cli import print_json
    from usv_salvage.onwater.replay import first_capture_s, replay_log

    report, result = replay_log(args.log)
    out = args.out if args.out is not None else args.log.with_suffix("")
    out.mkdir(parents=True, exist_ok=True)
    d = report.to_dict()
    d["first_capture_s"] = first_capture_s(result)
    d["final_distance_m"] = result.meta["summary"].get("final_distance_m")
    if len(result):
        result.to_csv(out / "timeseries.csv")
        d["timeseries"] = str(out / "timeseries.csv")
        if not args.no_plot:
            result.plot(out / "figure.png")
            d["figure"] = str(out / "figure.png")
    if args.json:
        print_json(d)
    else:
        verdict = "reproduced exactly" if report.identical else f"{report.mismatches} periods DIFFER"
        ctrl = f"the {report.controller} controller" if report.controller else "the controller"
        print(
            f"{report.cycles} periods ({report.controller_cycles} with {ctrl}, {report.commands} "
            f"commands): {verdict}"
        )
        if report.settings_difference:
            print(f"settings differ: {report.settings_difference}")
        if report.first_mismatch:
            print(f"first difference: {report.first_mismatch}")
        for key in ("first_capture_s", "final_distance_m", "figure"):
            if d.get(key) is not None:
                print(f"{key}: {d[key]}")
    return 0 if report.identical else 1
