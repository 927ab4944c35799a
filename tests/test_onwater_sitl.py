"""Integration against ArduPilot Rover SITL (motorboat-skid), in a private network namespace.

The binary comes from env USV_SALVAGE_ARDUROVER (the binary or its folder), `../shared/ardupilot`
relative to the repository root, or /work/shared/ardupilot; each run starts from a fresh temp
dir inside `unshare -n` (root needed). Skipped, with the reason, where neither exists."""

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
SPEEDUP = 10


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
        "duration_s": 200.0,
        "log": str(log),
        **args,
    }
    driver = Path(__file__).with_name("onwater_sitl_driver.py")
    cmd = f"ip link set lo up && exec {sys.executable} {driver} '{json.dumps(a)}'"
    r = subprocess.run(
        ["unshare", "-n", "sh", "-c", cmd],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=a["duration_s"] / SPEEDUP + 120,
    )
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    assert lines, f"driver failed: {r.stderr[-3000:]}"
    out = json.loads(lines[-1][7:])
    out["log"] = log
    print(
        f"\nSITL {args['output']}: {json.dumps({k: v for k, v in out.items() if k != 'summary'}, default=str)}"
    )
    s = out.get("summary", {})
    print(
        f"  periods {s.get('cycles')}, missed {s.get('missed_deadlines')}, events "
        f"{[e for _t, e in s.get('events', [])][:12]}"
    )
    return out


def test_sitl_guided_capture_of_a_drifting_target(tmp_path):
    out = run_sitl(tmp_path, output="guided")
    s = out["summary"]
    assert "active" in out["states"] and "released" not in out["states"]
    assert s["commands"].get("set_position_target_local_ned", 0) > 100
    assert out["first_capture_s"] is not None, out
    assert out["final_distance_m"] < 6.25
    report, _ = replay_log(out["log"])
    assert report.identical, report.first_mismatch


@pytest.mark.xfail(
    strict=False,
    reason="measured: median servo error 160 us against the inversion's prediction "
    "on SITL (38 % of steady samples within 10 us), not understood yet (ArduPilot's throttle "
    "slew or the sampling of SERVO_OUTPUT_RAW); the emulator, which models the same mixer, agrees",
)
def test_sitl_thrust_mode_drives_the_servos_the_mixer_inversion_predicts(tmp_path):
    """Thrust mode on SITL: engaged in MANUAL, RC overrides accepted, and ArduPilot's own skid-steer
    mixer puts out the servo PWM the inversion predicted. (No capture asserted: the paper-sim
    model's propeller commands do not fit SITL's motorboat -- see the README's "On the water".)"""
    out = run_sitl(tmp_path, output="thrust", duration_s=80.0)
    s = out["summary"]
    assert "active" in out["states"] and "released" not in out["states"]
    assert s["commands"].get("rc_channels_override", 0) > 100
    assert out["servo_samples"] >= 5, out
    assert out["servo_median_error_us"] <= 25, out
    report, _ = replay_log(out["log"])
    assert report.identical, report.first_mismatch


def test_sitl_operator_mode_change_releases_control(tmp_path):
    out = run_sitl(tmp_path, output="thrust", duration_s=60.0, operator_mode_at_s=15.0)
    assert out["released_reason"] == "mode changed to HOLD", out
    assert out["released_commands"] == ["none", "rc_release"] or out["released_commands"] == ["rc_release"]
    assert out["final_mode"] == 4  # the companion never took the mode back
