"""On the water: a MAVLink companion for ArduPilot boats around the salvage controller.

    from usv_salvage.onwater import Companion, CompanionSettings, TargetFeed, load_companion_boat

    feed = TargetFeed()                       # or UdpTargetFeed("udp:127.0.0.1:14600")
    # a preset or boat dir (its controller, or the output's default) or a load_companion_boat(...)
    comp = Companion("udpin:0.0.0.0:14550", "paper-sim", feed,
                     CompanionSettings(output="guided"), log_path="run.mcap")
    # perception thread: feed.submit_bearing_range(time.time(), bearing_cw_deg, range_m, time.time())
    comp.run(duration_s=600)

    # an identification trial before the boat has a model: plan in, identification log out
    comp = Companion("tcp:127.0.0.1:5760", trial_boat(15.0), None, CompanionSettings(output="thrust"),
                     trial=TrialPlan.from_csv("plan.csv"), trial_log_path="trial.csv")

Modules: `frames` (geodetic/compass/NED <-> the package's frame), `feed` (target observations),
`navigation` (own state from MAVLink, time sync, ages), `autopilot` (thrust calibration and the
skid-steer mixer inversion), `core` (the pure per-period decision: authority, failsafes,
commands), `link` (pymavlink), `clock` (real or simulated time, injected), `runner` (the
fixed-period loop), `trial` (trial plans and the identification log), `recorder` (MCAP flight
log), `replay` (re-run a log, exact comparison), `boat` (`--boat` resolution).
"""

from usv_salvage.onwater.autopilot import AutopilotConfig, rc_override_for, skid_steer_servo_outputs
from usv_salvage.onwater.boat import CompanionBoat, load_companion_boat, trial_boat
from usv_salvage.onwater.clock import ScaledClock, SteppedClock
from usv_salvage.onwater.core import CompanionCore, CompanionSettings, CycleInputs, CycleOutputs
from usv_salvage.onwater.feed import TargetFeed, TargetObservation, UdpTargetFeed
from usv_salvage.onwater.frames import Datum
from usv_salvage.onwater.replay import ReplayReport, replay_log
from usv_salvage.onwater.runner import Companion, RunSummary
from usv_salvage.onwater.trial import TrialLog, TrialPlan

__all__ = [
    "AutopilotConfig",
    "Companion",
    "CompanionBoat",
    "CompanionCore",
    "CompanionSettings",
    "CycleInputs",
    "CycleOutputs",
    "Datum",
    "ReplayReport",
    "RunSummary",
    "ScaledClock",
    "SteppedClock",
    "TargetFeed",
    "TargetObservation",
    "TrialLog",
    "TrialPlan",
    "UdpTargetFeed",
    "load_companion_boat",
    "rc_override_for",
    "replay_log",
    "skid_steer_servo_outputs",
    "trial_boat",
]
