"""Which salvage controller the companion flies: the boat's choice (predictive by default,
`[salvage] controller = "paper"` or `--controller` for the published STT), the same loader and
errors as the rest of the package, the output mapping for both, the flight log naming the
controller with its settings, and old (format 1) logs still replaying exactly."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from onwater_emulator import LockstepWorld
from usv_salvage.boat import load_boat
from usv_salvage.errors import ParameterError, ScenarioError
from usv_salvage.onwater import CompanionCore, CompanionSettings, CycleInputs, load_companion_boat
from usv_salvage.onwater.autopilot import rc_override_for
from usv_salvage.onwater.core import STOP_PHASES
from usv_salvage.onwater.frames import psi_to_compass
from usv_salvage.onwater.recorder import FlightRecorder, dumps, read_log
from usv_salvage.onwater.replay import boat_from_meta, replay_log
from usv_salvage.onwater.runner import Companion, controller_factory_for, controller_meta, guided_boat
from usv_salvage.salvage import (
    MissionSettings,
    PaperSalvageController,
    Phase,
    PredictiveSalvageController,
    SalvageParams,
)
from usv_salvage.salvage.mission import PHASE_NAMES
from usv_salvage.sim import Environment, TargetMotion
from usv_salvage.types import VesselState

GUIDED, MANUAL, HOLD_MODE = 15, 0, 4
PREDICTIVE = load_companion_boat("paper-sim")
PAPER = load_companion_boat("paper-sim", "paper")
# the keys a flight log's meta had before the controller was named (format 1)
FORMAT1_KEYS = ("format", "package_version", "boat", "vessel", "gains", "salvage", "n_max_rps", "autopilot",
                "settings", "rate_hz", "time_scale", "controller_class", "trial_plan", "connect", "datum")


def write_boat(tmp_path, salvage_lines: str, name: str = "boat"):
    text = (load_boat_text("paper-sim").split("[salvage]")[0] + "[salvage]\n" + salvage_lines + "\n")
    d = tmp_path / name
    d.mkdir()
    (d / "boat.toml").write_text(text)
    return d


def load_boat_text(name: str) -> str:
    from usv_salvage.boat import boats_dir

    return (boats_dir() / f"{name}.toml").read_text()


# --- the choice ---------------------------------------------------------------------------------


def test_the_default_is_the_predictive_controller_with_mission_settings():
    assert PREDICTIVE.controller == "predictive"
    assert PREDICTIVE.salvage == MissionSettings(workspace_radius_m=6.25)
    ctrl = controller_factory_for(PREDICTIVE)()
    assert isinstance(ctrl, PredictiveSalvageController) and ctrl.settings == PREDICTIVE.salvage
    # the same controller as the package builds for this boat anywhere else
    ref = PredictiveSalvageController.from_boat("paper-sim")
    assert ctrl.derived.values == ref.derived.values


def test_guided_output_flies_the_published_stt_unless_something_names_a_controller(tmp_path):
    assert load_companion_boat("paper-sim", output="guided").controller == "paper"
    assert load_companion_boat("paper-sim", output="thrust").controller == "predictive"
    assert load_companion_boat("paper-sim", "predictive", output="guided").controller == "predictive"
    d = write_boat(tmp_path, 'controller = "predictive"\nworkspace_radius_m = 6.25')
    assert load_companion_boat(d, output="guided").controller == "predictive"  # the file's choice


def test_the_boat_file_or_the_override_chooses_the_published_stt(tmp_path):
    d = write_boat(tmp_path, 'controller = "paper"\nworkspace_radius_m = 6.25\nrapid_speed_mps = 4.0')
    boat = load_companion_boat(d)
    assert boat.controller == "paper" and boat.salvage == SalvageParams(workspace_radius_m=6.25,
                                                                        rapid_speed_mps=4.0)
    ctrl = controller_factory_for(boat)()
    assert isinstance(ctrl, PaperSalvageController)
    assert ctrl.params == boat.salvage and ctrl.gains == load_boat("paper-sim").gains
    # --controller overrides the file, both ways
    assert PAPER.controller == "paper" and PAPER.salvage == SalvageParams(workspace_radius_m=6.25)
    d2 = write_boat(tmp_path, 'controller = "paper"\nworkspace_radius_m = 6.25', "boat2")
    assert load_companion_boat(d2, "predictive").salvage == MissionSettings(workspace_radius_m=6.25)


def test_the_predictive_controller_is_derived_for_the_control_period():
    ctrl = controller_factory_for(PREDICTIVE, dt_s=0.05)()
    assert ctrl.dt_s == 0.05
    assert ctrl.derived.values == PredictiveSalvageController(PREDICTIVE.vessel, PREDICTIVE.salvage,
                                                              dt_s=0.05).derived.values


@pytest.mark.parametrize("lines,field,words", [
    ('controller = "rudder"\nworkspace_radius_m = 6.25', "salvage.controller", ["'rudder'", "paper"]),
    # a field of the published STT's settings under the predictive controller
    ("workspace_radius_m = 6.25\naux_circle_ratio = 0.8", "salvage.aux_circle_ratio",
     ["0.8", 'SalvageParams field: controller = "paper"']),
    ('controller = "paper"\nworkspace_radius_m = 6.25\ntarget_radius_m = 0.3', "salvage.target_radius_m",
     ["0.3"]),
    # no room between the hull side and the reach (predictive), checked when the boat is loaded
    ("workspace_radius_m = 1.0", "salvage.workspace_radius_m", ["1.0", "room between the hull"]),
    ("workspace_radius_m = 6.25\ntransit_speed_mps = 50.0", "salvage.transit_speed_mps",
     ["50.0", "top speed"]),
    ('controller = "paper"\nworkspace_radius_m = 0.9', "salvage.workspace_radius_m",
     ["0.9", "half the beam"]),
])
def test_a_bad_salvage_section_is_an_error_naming_file_field_and_value(tmp_path, lines, field, words):
    d = write_boat(tmp_path, lines)
    with pytest.raises(ScenarioError) as e:
        load_companion_boat(d)
    assert e.value.field == field and str(d) in str(e.value), str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_controller_arguments_are_errors():
    with pytest.raises(ParameterError, match="'rudder'.*predictive"):
        load_companion_boat("paper-sim", "rudder")
    with pytest.raises(ParameterError, match="controller"):
        load_companion_boat(PREDICTIVE, "paper")  # a built boat is not re-chosen silently
    assert load_companion_boat(PREDICTIVE, "predictive") is PREDICTIVE
    with pytest.raises(ParameterError, match="MissionSettings"):
        dataclasses.replace(PAPER, controller="predictive")
    with pytest.raises(ParameterError, match="'kalman'"):
        dataclasses.replace(PAPER, controller="kalman")


def test_cli_controller_option(tmp_path, capsys):
    from usv_salvage.cli import main

    base = ["mavlink", "--connect", "udpout:127.0.0.1:9", "--boat", "paper-sim", "--target",
            "udp:127.0.0.1:0"]
    assert main([*base, "--controller", "rudder"]) == 2
    assert "--controller" in capsys.readouterr().err
    plan = tmp_path / "plan.csv"
    plan.write_text("time_s,n_left_rps,n_right_rps\n0.0,0,0\n")
    code = main(["mavlink", "--connect", "udpout:127.0.0.1:9", "--boat", "paper-sim", "--trial", str(plan),
                 "--log-csv", str(tmp_path / "t.csv"), "--controller", "paper"])
    err = capsys.readouterr().err
    assert code == 2 and "controller" in err and "'paper'" in err and "--trial" in err, err
    # a short run against nothing: the log names the controller asked for
    log = tmp_path / "cli.mcap"
    assert main([*base, "--controller", "paper", "--duration-s", "0.3", "--log", str(log), "--quiet"]) == 0
    capsys.readouterr()
    meta, _cycles, _ = read_log(log)
    assert meta["controller"] == "paper" and meta["controller_class"].endswith("controller.SalvageController")


# --- the output mapping -------------------------------------------------------------------------


def test_both_controllers_use_the_phase_names_the_core_maps():
    stop = set(STOP_PHASES) - {"trial_done"}
    assert stop <= set(PHASE_NAMES) and stop <= {p.value for p in Phase}
    assert set(PHASE_NAMES) == {p.value for p in Phase}


@pytest.mark.parametrize("boat", [PREDICTIVE, PAPER], ids=["predictive", "paper"])
@pytest.mark.parametrize("output,mode", [("guided", GUIDED), ("thrust", MANUAL)])
def test_commands_come_from_the_controllers_output(boat, output, mode):
    """guided: the desired heading (compass) and signed speed; thrust: the propeller commands
    through the mixer inversion; waiting / target lost: stop. For each controller."""
    c = CompanionCore(CompanionSettings(output=output, arm=True), controller_factory_for(boat),
                      boat.n_max_rps, boat.autopilot)
    nav = VesselState(0.0, 0.0, 0.3, 0.5, 0.0, 0.0)
    c.step(CycleInputs(0.0, 0.1, HOLD_MODE, False, True, nav, 0.05))
    out = c.step(CycleInputs(0.1, 0.1, mode, True, True, nav, 0.05))
    assert out.state == "active" and out.control.phase == "waiting" and out.command == c.stop_command()
    moving = []
    for k in range(2, 60):
        out = c.step(CycleInputs(0.1 * k, 0.1, mode, True, True, nav, 0.05, 0.4, 40.0))
        ctl, cmd = out.control, out.command
        assert ctl is not None and out.reason == ""
        if output == "guided":
            assert cmd.kind == "guided" and cmd.speed_mps == ctl.u_d_mps
            assert cmd.yaw_cw_rad == psi_to_compass(ctl.psi_d_rad)
        else:
            rc = rc_override_for(ctl.propellers.n_left_rps, ctl.propellers.n_right_rps, boat.n_max_rps,
                                 boat.autopilot)
            assert (cmd.kind, cmd.steering_pwm_us, cmd.throttle_pwm_us) == ("rc", rc.steering_pwm_us,
                                                                             rc.throttle_pwm_us)
            assert (cmd.motor_left, cmd.motor_right) == (rc.motor_left, rc.motor_right)
        moving.append(abs(ctl.propellers.n_left_rps) + abs(ctl.propellers.n_right_rps) > 0.0)
    assert any(moving) and math.isfinite(out.control.diagnostics["reject_code"])


# --- the flight log -------------------------------------------------------------------------------


def lockstep_companion(boat, output, log=None):
    current = Environment.from_current(0.2, math.pi / 4)
    target = TargetMotion(30.0, 12.0, current.current_x_mps, current.current_y_mps)
    world = LockstepWorld(boat.vessel, target, initial=VesselState(), environment=current,
                          autopilot=boat.autopilot)
    return Companion(world.companion_port, boat, world.feed, CompanionSettings(output=output, arm=True),
                     log_path=log, clock=world.clock)


@pytest.mark.parametrize("boat", [PREDICTIVE, PAPER], ids=["predictive", "paper"])
def test_the_meta_names_the_controller_and_rebuilds_it(boat):
    meta = json.loads(dumps(lockstep_companion(boat, "guided").meta()))
    assert meta["format"] == "usv-salvage flight log 2" and meta["controller"] == boat.controller
    flown = guided_boat(boat).salvage   # guided: ArduPilot's loops apply the thrust, not ours
    assert meta["salvage"] == json.loads(dumps(flown.to_dict()))
    if boat.controller == "predictive":
        assert meta["salvage"]["thrust_applied"] is False and boat.salvage.thrust_applied is True
        thrust = json.loads(dumps(lockstep_companion(boat, "thrust").meta()))
        assert thrust["salvage"] == json.loads(dumps(boat.salvage.to_dict()))
    cls = PredictiveSalvageController if boat.controller == "predictive" else PaperSalvageController
    assert meta["controller_class"] == f"{cls.__module__}.{cls.__qualname__}"
    assert meta["controller_dt_s"] == 0.1
    if boat.controller == "predictive":
        assert meta["derived_settings"] == controller_factory_for(guided_boat(boat))().derived.values
    else:
        assert meta["derived_settings"] is None
    again = boat_from_meta(meta)
    assert (again.controller, again.salvage, again.gains, again.vessel) == (boat.controller, flown,
                                                                            boat.gains, boat.vessel)


def run_lockstep(boat, output, log, duration_s=40.0):
    return lockstep_companion(boat, output, log).run(duration_s)


def rewrite_log(src, dst, change):
    """The log `src` with its meta passed through `change` (the cycles as recorded)."""
    meta, cycles, _ = read_log(src)
    rec = FlightRecorder(dst, change(dict(meta)))
    for k, c in enumerate(cycles):
        rec.cycle(k + 1, c["inputs"], c["outputs"], c.get("io", {}))
    rec.close()
    return dst


def format1(meta):
    """A meta as the companion wrote it before the controller was named."""
    old = {k: meta[k] for k in FORMAT1_KEYS}
    old["format"] = "usv-salvage flight log 1"
    return old


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("paper") / "paper.mcap"
    run_lockstep(PAPER, "thrust", log)
    return log


def test_an_old_log_of_the_published_stt_still_replays_exactly(paper_log, tmp_path):
    old = rewrite_log(paper_log, tmp_path / "old.mcap", format1)
    meta, _c, _ = read_log(old)
    assert "controller" not in meta
    assert meta["controller_class"] == "usv_salvage.salvage.controller.SalvageController"
    report, result = replay_log(old)
    assert report.identical, report.first_mismatch
    assert report.controller == "paper" and report.controller_cycles > 300
    assert result.meta["summary"]["aux_radius_m"] == 5.0


def test_a_log_replays_only_with_the_controller_it_names(paper_log, tmp_path):
    def as_predictive(meta):
        meta.update(controller_meta(PREDICTIVE, None, 0.1), salvage=PREDICTIVE.salvage.to_dict())
        return meta

    report, _ = replay_log(rewrite_log(paper_log, tmp_path / "p.mcap", as_predictive))
    assert report.controller == "predictive" and not report.identical and report.mismatches > 0
    assert report.first_mismatch["difference"].startswith(("command.", "control."))


@pytest.mark.parametrize("change,field,words", [
    (lambda m: {**format1(m), "controller_class": "my.Controller"}, "meta.controller_class",
     ["my.Controller"]),
    (lambda m: {**m, "controller": "rudder"}, "meta.controller", ["'rudder'", "paper"]),
    (lambda m: {**m, "salvage": {**m["salvage"], "workspace_radius_m": -1.0}},
     "meta.salvage.workspace_radius_m", ["-1.0"]),
    (lambda m: {k: v for k, v in m.items() if k != "autopilot"}, "meta.autopilot", ["a value"]),
])
def test_a_bad_meta_is_an_error_naming_the_field(paper_log, tmp_path, change, field, words):
    bad = rewrite_log(paper_log, tmp_path / "bad.mcap", change)
    with pytest.raises(ScenarioError) as e:
        replay_log(bad)
    assert e.value.field == field and str(bad) in str(e.value), str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


@pytest.fixture(scope="module")
def predictive_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("predictive") / "predictive.mcap"
    run_lockstep(PREDICTIVE, "guided", log, duration_s=15.0)
    return log


# Written by the companion before the controller was named (commit 4ad0f3b, format 1: paper-sim,
# thrust, 12 s of `python tests/onwater_emulator.py LOG --output thrust --duration-s 12`).
FORMAT1_LOG = Path(__file__).with_name("data") / "flight_log_format1_paper_thrust.mcap"


def test_a_format1_log_written_by_the_old_companion_replays_exactly():
    meta, cycles, _ = read_log(FORMAT1_LOG)
    assert meta["format"] == "usv-salvage flight log 1" and "controller" not in meta
    assert meta["controller_class"] == "usv_salvage.salvage.controller.SalvageController"
    report, _ = replay_log(FORMAT1_LOG)
    assert report.identical, report.first_mismatch
    assert report.controller == "paper" and report.cycles == len(cycles) == 120
    assert report.controller_cycles == report.commands == 97


def test_a_predictive_log_replays_exactly_and_names_its_controller(predictive_log):
    meta, _c, _ = read_log(predictive_log)
    assert meta["controller"] == "predictive" and meta["salvage"]["workspace_radius_m"] == 6.25
    report, _ = replay_log(predictive_log)
    assert report.identical, (report.first_mismatch, report.settings_difference)
    assert report.controller == "predictive" and report.controller_cycles > 100


def test_a_changed_setting_in_the_meta_is_a_difference(predictive_log, tmp_path):
    def smaller(meta):
        meta["salvage"] = {**meta["salvage"], "workspace_radius_m": 6.0}
        return meta

    assert read_log(predictive_log)[0]["salvage"]["workspace_radius_m"] == 6.25
    report, _ = replay_log(rewrite_log(predictive_log, tmp_path / "s.mcap", smaller))
    assert not report.identical and report.mismatches > 100, report.to_dict()
    assert report.first_mismatch["difference"].startswith("command."), report.first_mismatch
    assert report.settings_difference.startswith("derived_settings."), report.settings_difference


def test_a_changed_derivation_is_named_by_the_replay(predictive_log, tmp_path):
    def tamper(meta):
        meta["derived_settings"] = {**meta["derived_settings"], "hold_abeam_m": 1.0}
        return meta

    report, _ = replay_log(rewrite_log(predictive_log, tmp_path / "t.mcap", tamper))
    assert not report.identical and report.mismatches == 0
    assert report.settings_difference.startswith("derived_settings.hold_abeam_m: recorded 1.0")


def _without(meta, key):
    return {k: v for k, v in meta.items() if k != key}


@pytest.mark.parametrize("change,field,words", [
    # the settings of the other controller
    (lambda m: {**m, "salvage": PAPER.salvage.to_dict()}, "meta.salvage.",
     ["expected", 'SalvageParams field: controller = "paper"']),
    (lambda m: {**m, "controller": "paper"}, "meta.salvage.",
     ['MissionSettings field: controller = "predictive"']),
    (lambda m: _without(m, "controller"), "meta.controller", ["predictive", "names the controller"]),
    (lambda m: {**m, "format": "usv-salvage flight log 9"}, "meta.format", ["log 9", "log 1", "log 2"]),
    (lambda m: _without(m, "format"), "meta.format", ["a value"]),
    (lambda m: {**m, "controller_dt_s": "fast"}, "meta.controller_dt_s", ["'fast'", "a number in"]),
    (lambda m: {**m, "rate_hz": -1}, "meta.rate_hz", ["-1", "a number in [0.5, 100]"]),
    (lambda m: _without(m, "derived_settings"), "meta.derived_settings", ["None", "derived settings"]),
    (lambda m: {**m, "settings": {**m["settings"], "speed": 1}}, "meta.settings", ["CompanionSettings"]),
    (lambda m: {**m, "salvage": {**m["salvage"], "workspace_radius_m": 1.0}},
     "meta.salvage.workspace_radius_m", ["1.0", "room between the hull"]),
])
def test_a_bad_predictive_meta_is_an_error_naming_the_field(predictive_log, tmp_path, change, field, words):
    bad = rewrite_log(predictive_log, tmp_path / "bad.mcap", change)
    with pytest.raises(ScenarioError) as e:
        replay_log(bad)
    assert e.value.field.startswith(field) and str(bad) in str(e.value), str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_a_paper_meta_checked_against_the_vessel_is_an_error(paper_log, tmp_path):
    def narrow(meta):
        meta["salvage"] = {**meta["salvage"], "workspace_radius_m": 0.9}
        return meta

    with pytest.raises(ScenarioError) as e:
        replay_log(rewrite_log(paper_log, tmp_path / "n.mcap", narrow))
    assert e.value.field == "meta.salvage.workspace_radius_m", str(e.value)
    assert "0.9" in str(e.value) and "half the beam" in str(e.value), str(e.value)
