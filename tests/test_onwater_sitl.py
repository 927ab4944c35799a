"""Integration against ArduPilot Rover SITL (motorboat-skid), in a private network namespace.

The binary comes from env USV_SALVAGE_ARDUROVER (the binary or its folder), `../shared/ardupilot`
relative to the repository root, or /work/shared/ardupilot; each run starts from a fresh temp
dir inside `unshare -n` (root needed). Skipped, with the reason, where neither exists.

Timing: SITL boots at 20x until its EKF has a position, then runs `SPEEDUP` times faster than
real time, and the companion (`usv-salvage mavlink`, its own process, as a user runs it) at the
same `--time-scale`: one 0.1 s control period is 25 ms of wall time, which a loaded 2-core
machine keeps (figures in docs/decisions.md, "SITL tests"; each test prints the companion's own
deadline and work figures). The assertions are about behaviour, never about wall time.

The salvage controller is the companion's default for the boat and output (paper-sim: the
published STT in guided output, the predictive one in thrust output); env
USV_SALVAGE_SITL_CONTROLLER=predictive (or paper) passes `--controller` to the companion of the
guided and thrust tests, to fly the other one on SITL without doubling the tests' time."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from usv_salvage.onwater import replay_log

ROOT = Path(__file__).resolve().parents[1]
SPEEDUP = 4
BOOT_WALL_S = 30  # SITL boots at 20x until its EKF has a position: ~3 s wall, generous bound


def find_ardurover() -> tuple[str, str] | None:
    cands = []
    env = os.environ.get("USV_SALVAGE_ARDUROVER")
    if env:
        cands.append(Path(env))
    cands += [ROOT.parent / "shared" / "ardupilot", Path("/work/shared/ardupilot")]
    for c in cands:
        binary = c / "ardurover" if c.is_dir() else c
        if binary.is_file() and os.access(binary, os.X_OK):
            folder = binary.parent
            if (folder / "rover.parm").is_file():
                return str(binary.resolve()), str(folder.resolve())
    return None


def _namespace_reason() -> str | None:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare/ip not available"
    r = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    return None if r.returncode == 0 else f"network namespaces unavailable ({r.stderr.decode().strip()})"


FOUND = find_ardurover()
NS = _namespace_reason()
pytestmark = [
    pytest.mark.skipif(FOUND is None, reason="no ArduPilot Rover SITL binary (set USV_SALVAGE_ARDUROVER)"),
    pytest.mark.skipif(FOUND is not None and NS is not None, reason=str(NS)),
]
CONTROLLER = os.environ.get("USV_SALVAGE_SITL_CONTROLLER") or None
# what the README's "On the water" tells the operator to set for thrust mode
THRUST_PARAMS = {"MOT_SLEWRATE": 0}


def run_sitl(tmp_path, **args) -> dict:
    binary, folder = FOUND
    log = tmp_path / f"{args['output']}.mcap"
    a = {
        "binary": binary,
        "folder": folder,
        "speedup": SPEEDUP,
        "boat": "paper-sim",
        "x0": 6.0,
        "y0": 40.0,
        "drift_mps": 0.1,
        "duration_s": 130.0,
        "log": str(log),
        **({"controller": CONTROLLER} if CONTROLLER and "trial" not in args else {}),
        **args,
    }
    driver = Path(__file__).with_name("onwater_sitl_driver.py")
    cmd = f"ip link set lo up && exec {sys.executable} {driver} '{json.dumps(a)}'"
    r = subprocess.run(
        ["unshare", "-n", "sh", "-c", cmd],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=a["duration_s"] / SPEEDUP + BOOT_WALL_S + 180,
    )
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, f"driver failed: {r.stderr[-3000:]}"
    out = json.loads(lines[-1][7:])
    out["log"] = log
    s = out.get("summary", {})
    shown = {k: v for k, v in out.items() if k not in ("summary", "log")}
    print(f"\nSITL {args['output']}: {json.dumps(shown, default=str)}")
    scale = SPEEDUP
    print(
        f"  periods {s.get('cycles')}, missed deadlines {s.get('missed_deadlines')}, work (wall ms) "
        f"p50 {1e3 * s.get('work_p50_s', 0) / scale:.1f} p99 {1e3 * s.get('work_p99_s', 0) / scale:.1f}; "
        f"events {[e for _t, e in s.get('events', []) if not e.startswith('autopilot:')][:10]}"
    )
    assert out.get("exit_code") == 0, s
    return out


def test_sitl_guided_capture_of_a_drifting_target(tmp_path):
    """Guided output, the published STT (the default there): capture, hold, and the hull
    rectangle never in contact with the target's disc. SITL's motorboat turns only with
    way on (its yaw rate is its speed over a turning circle), so the test sets what the README
    tells such a boat to set, `guided_turn_speed_mps` (docs/decisions.md, "Guided output flies
    the published STT", has both controllers' figures on this test)."""
    ap = tmp_path / "autopilot.toml"
    ap.write_text("[autopilot]\nguided_turn_speed_mps = 0.5\n")
    out = run_sitl(tmp_path, output="guided", autopilot=str(ap))
    s = out["summary"]
    assert out["controller"] == (CONTROLLER or "paper"), out  # the log names what flew
    assert "active" in out["states"] and "released" not in out["states"]
    assert s["commands"].get("set_position_target_local_ned", 0) > 1000
    assert out["first_capture_s"] is not None, out
    assert out["captured_at_end"] and out["final_distance_m"] < 6.25
    assert out["held_fraction_after_capture"] >= 0.8, out
    assert out["min_hull_clearance_m"] > 0.0, out  # the hull rectangle never touched the target's disc
    report, _ = replay_log(out["log"])
    assert report.identical, report.first_mismatch


def test_sitl_thrust_mode_and_the_operators_mode_change(tmp_path):
    """Thrust mode on SITL with the parameters the README asks for, the salvage controller
    driving: RC overrides accepted and turned by ArduPilot's mixer into the predicted servo PWM
    (median error <= 1 us on the samples whose RC input is unchanged around them), then the
    operator switches to HOLD on the second link (5762): the companion releases the RC overrides
    at once and never takes the mode back. (The every-sample servo check is in the trial test,
    whose commands are held; capture in thrust mode: see the README's "On the water".)"""
    out = run_sitl(tmp_path, output="thrust", duration_s=65.0, params=THRUST_PARAMS, operator_mode_at_s=35.0)
    s = out["summary"]
    assert all(out["params_set"].values()), out["params_set"]
    assert s["parameter_mismatches"] == {}
    assert s["commands"].get("rc_channels_override", 0) > 250  # about 10 a second until the takeover
    assert out["servo_samples"] >= 100, out  # the companion's RC inputs reached the mixer
    # and the mixer put out what the inversion predicted (median; a sample can straddle a change)
    assert out["servo_error_us_p50_p99"][0] <= 1.0, out
    assert out["released_reason"] == "mode changed to HOLD", out
    assert out["released_commands"][:3] == ["rc_release"] * 3, out
    assert set(out["released_commands"][3:]) <= {"none"}
    assert out["final_mode"] == 4  # the companion never took the mode back
    report, _ = replay_log(out["log"])
    assert report.identical, report.first_mismatch


# held commands covering the mixer's cases: ahead, astern (steering reversed), turns both ways at
# speed and astern, full differential, saturation, inside the RC dead zone, neutral
MIXER_STEPS = [(0.0, 0.0), (7.5, 7.5), (15.0, 15.0), (12.0, 3.0), (3.0, 12.0), (-7.5, -7.5), (-12.0, -3.0),
               (-3.0, -12.0), (15.0, -15.0), (-15.0, 15.0), (0.2, 0.1), (9.0, 6.0), (0.0, 0.0)]


def test_sitl_trial_records_the_identification_log(tmp_path):
    """A trial plan through MAVLink in thrust mode (commands held 2 s each): ArduPilot's own
    skid-steer mixer puts out, on every steady sample (the RC input unchanged in the RC reports
    before and after it), the servo PWM the companion's inversion predicted, to 1 us (ArduPilot
    truncates the PWM towards trim); the log has one row per navigation sample at >= 5 Hz; the
    applied propeller speeds come from SERVO_OUTPUT_RAW and follow the commands (rows in a
    failsafe, which a loaded machine can cause, are commanded neutral and logged as such); the
    boat moves ahead under ahead thrust."""
    import csv

    plan = tmp_path / "plan.csv"
    rows = ["time_s,n_left_rps,n_right_rps"]
    hold = 20  # rows of 0.1 s
    for k in range(hold * len(MIXER_STEPS)):
        n = MIXER_STEPS[k // hold]
        rows.append(f"{0.1 * k:.1f},{n[0]},{n[1]}")
    plan.write_text("\n".join(rows) + "\n")
    log_csv = tmp_path / "trial.csv"
    out = run_sitl(tmp_path, output="thrust", duration_s=60.0, params=THRUST_PARAMS, trial=str(plan),
                   log_csv=str(log_csv))
    s = out["summary"]
    assert s["trial_rows"] >= 5 * 0.9 * 2 * len(MIXER_STEPS) and s["trial_rows_predicted"] <= 3, s
    assert out["servo_samples"] >= 200, out
    assert out["servo_max_error_us"] <= 1.0, out
    with open(log_csv, newline="") as f:
        data = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    t = [r["time_s"] for r in data]
    assert all(b > a for a, b in zip(t, t[1:], strict=False))
    assert max(b - a for a, b in zip(t, t[1:], strict=False)) <= 0.5

    def cmd(r):
        return r["n_left_cmd_rps"], r["n_right_cmd_rps"]

    # applied = commanded once a command has been held for 0.4 s (five rows): on a loaded machine
    # (the suite in parallel) SITL's servo report came 0.3 s after a step (make test, 2026-12-24)
    held = [data[k] for k in range(4, len(data)) if len({cmd(data[k - j]) for j in range(5)}) == 1]
    assert len(held) >= 0.5 * len(data)
    for r in held:
        assert abs(r["n_left_rps"] - r["n_left_cmd_rps"]) <= 0.2, r
        assert abs(r["n_right_rps"] - r["n_right_cmd_rps"]) <= 0.2, r
    ahead = [r for r in held if cmd(r) == (7.5, 7.5)]
    assert ahead and max(r["u_mps"] for r in ahead) > 1.0
    report, _ = replay_log(out["log"])
    assert report.identical, report.first_mismatch
