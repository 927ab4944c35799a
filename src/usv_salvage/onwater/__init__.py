"""On the water: a MAVLink companion for ArduPilot boats around the salvage controller.

    from usv_salvage.onwater import Companion, CompanionSettings, TargetFeed, load_companion_boat

    feed = TargetFeed()                       # or UdpTargetFeed("udp:127.0.0.1:14600")
    comp = Companion("udpin:0.0.0.0:14550", load_companion_boat("paper-sim"), feed,
                     CompanionSettings(output="guided"), log_path="run.mcap")
    # perception thread: feed.submit_bearing_range(time.time(), bearing_cw_deg, range_m, time.time())
    comp.run(duration_s=600)

Modules: `frames` (geodetic/compass/NED <-> the package's frame), `feed` (target observations),
`navigation` (own state from MAVLink, time sync, ages), `autopilot` (thrust calibration and the
skid-steer mixer inversion), `core` (the pure per-period decision: authority, failsafes,
commands), `link` (pymavlink), `runner` (the fixed-period loop), `recorder` (MCAP flight log),
`replay` (re-run a log, exact comparison), `boat` (`--boat` resolution).
"""

from usv_salvage.onwater.autopilot import AutopilotConfig, rc_override_for, skid_steer_servo_outputs
from usv_salvage.onwater.boat import CompanionBoat, load_companion_boat
from usv_salvage.onwater.core import CompanionCore, CompanionSettings, CycleInputs, CycleOutputs
from usv_salvage.onwater.feed import TargetFeed, TargetObservation, UdpTargetFeed
from usv_salvage.onwater.frames import Datum
from usv_salvage.onwater.replay import ReplayReport, replay_log
from usv_salvage.onwater.runner import Companion, RunSummary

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
    "TargetFeed",
    "TargetObservation",
    "UdpTargetFeed",
    "load_companion_boat",
    "rc_override_for",
    "replay_log",
    "skid_steer_servo_outputs",
]
