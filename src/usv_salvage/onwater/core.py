"""The companion's decision for one control period, as a pure function of its inputs.

`CompanionCore.step(CycleInputs) -> CycleOutputs` holds everything that decides what is sent to
the autopilot: who has control, the failsafes, the controller call and the command it becomes.
It reads no clock and does no I/O, so the flight recorder stores its inputs and outputs and
`replay` re-runs it on them bit for bit.

Control authority (`state`):
- `waiting_autopilot` (no HEARTBEAT yet) -> `engaging`: when the own navigation is fresh (and,
  for GUIDED, the EKF reports an absolute horizontal position, not constant-position mode) the
  companion requests its mode (GUIDED for output `guided`, MANUAL for `thrust`) once per
  `request_interval_s`; arming is requested only with `arm = True`, otherwise it waits for the
  operator to arm. It never requests the mode again once the mode has been seen set.
- `active`: mode set and armed. Each period the controller runs on the navigation and the
  target, and its output becomes a command. The controller is built fresh on entry and after
  every failsafe (no stale integrators or plans).
- failsafes (stay `active`, command "stop", `reason` says why, recover by themselves): no
  autopilot HEARTBEAT for `heartbeat_timeout_s` (1.5 s), navigation older than `nav_timeout_s`
  (0.5 s), the controller rejecting its input. The controller's own phases WAITING (no target
  yet) and TARGET_LOST (not seen for its `lost_timeout_s`) also stop, with that reason.
  "stop" is zero speed and zero turn rate in GUIDED, neutral steering and throttle in thrust mode.
- `released`: the mode was changed away from the companion's (by the operator, or by an
  autopilot failsafe) or the vehicle was disarmed. Control is given up at once (thrust mode:
  the RC overrides are released) and never taken back in this run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from usv_salvage.angles import wrap_angle
from usv_salvage.onwater.autopilot import GUIDED_TURN_ANGLE_RAD, AutopilotConfig, rc_override_for
from usv_salvage.onwater.frames import psi_to_compass
from usv_salvage.types import ControlOutput, VesselState

MODE_NUMBERS = {
    "MANUAL": 0,
    "ACRO": 1,
    "STEERING": 3,
    "HOLD": 4,
    "LOITER": 5,
    "FOLLOW": 6,
    "SIMPLE": 7,
    "DOCK": 8,
    "CIRCLE": 9,
    "AUTO": 10,
    "RTL": 11,
    "SMART_RTL": 12,
    "GUIDED": 15,
    "INITIALISING": 16,
}
MODE_NAMES = {v: k for k, v in MODE_NUMBERS.items()}
OUTPUTS = ("guided", "thrust")
STOP_PHASES = {
    "waiting": "waiting for the target",
    "target_lost": "target lost (controller timeout)",
    "trial_done": "trial complete",
}


def mode_name(mode: int | None) -> str:
    return "unknown" if mode is None else MODE_NAMES.get(mode, f"mode {mode}")


@dataclass(frozen=True)
class CompanionSettings:
    output: str = "guided"
    arm: bool = False
    heartbeat_timeout_s: float = 1.5
    nav_timeout_s: float = 0.5
    request_interval_s: float = 1.0
    release_repeats: int = 3

    def __post_init__(self) -> None:
        from usv_salvage.errors import ParameterError

        if self.output not in OUTPUTS:
            raise ParameterError("output", self.output, f"one of {list(OUTPUTS)}", "companion")
        for name in ("heartbeat_timeout_s", "nav_timeout_s", "request_interval_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "a number > 0", "companion")

    @property
    def mode(self) -> int:
        return MODE_NUMBERS["GUIDED"] if self.output == "guided" else MODE_NUMBERS["MANUAL"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "output": self.output,
            "arm": self.arm,
            "heartbeat_timeout_s": self.heartbeat_timeout_s,
            "nav_timeout_s": self.nav_timeout_s,
            "request_interval_s": self.request_interval_s,
            "release_repeats": self.release_repeats,
        }


@dataclass(frozen=True)
class CycleInputs:
    """Everything one period's decision depends on (companion clock, seconds)."""

    t_s: float
    heartbeat_age_s: float | None = None
    mode: int | None = None
    armed: bool = False
    ekf_ok: bool = False
    nav: VesselState | None = None
    nav_age_s: float | None = None
    target_bearing_rad: float | None = None  # global, counter-clockwise from east
    target_range_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        nav = (
            None
            if self.nav is None
            else {k: getattr(self.nav, k) for k in ("x_m", "y_m", "psi_rad", "u_mps", "v_mps", "r_radps")}
        )
        return {
            "t_s": self.t_s,
            "heartbeat_age_s": self.heartbeat_age_s,
            "mode": self.mode,
            "armed": self.armed,
            "ekf_ok": self.ekf_ok,
            "nav": nav,
            "nav_age_s": self.nav_age_s,
            "target_bearing_rad": self.target_bearing_rad,
            "target_range_m": self.target_range_m,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CycleInputs:
        nav = None if d.get("nav") is None else VesselState(**d["nav"])
        return cls(
            d["t_s"],
            d.get("heartbeat_age_s"),
            d.get("mode"),
            bool(d.get("armed")),
            bool(d.get("ekf_ok")),
            nav,
            d.get("nav_age_s"),
            d.get("target_bearing_rad"),
            d.get("target_range_m"),
        )


@dataclass(frozen=True)
class Command:
    """What goes to the autopilot this period. kind: none | guided | guided_stop | rc | rc_release."""

    kind: str = "none"
    yaw_cw_rad: float | None = None  # guided: compass heading
    speed_mps: float | None = None  # guided: signed speed (vx)
    steering_pwm_us: int | None = None  # rc
    throttle_pwm_us: int | None = None  # rc
    motor_left: float | None = None  # rc: what the mixer will output
    motor_right: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if v is not None}


NO_COMMAND = Command()


@dataclass
class CycleOutputs:
    state: str
    reason: str
    command: Command = NO_COMMAND
    requests: list[str] = field(default_factory=list)
    events: list[str] = field(default_factory=list)
    control: ControlOutput | None = None
    controller_reset: bool = False

    def to_dict(self) -> dict[str, Any]:
        ctrl = None
        if self.control is not None:
            c = self.control
            ctrl = {
                "n_left_rps": c.propellers.n_left_rps,
                "n_right_rps": c.propellers.n_right_rps,
                "saturated": bool(c.propellers.saturated),
                "psi_d_rad": c.psi_d_rad,
                "u_d_mps": c.u_d_mps,
                "phase": c.phase,
                "diagnostics": {k: c.diagnostics[k] for k in sorted(c.diagnostics)},
            }
        return {
            "state": self.state,
            "reason": self.reason,
            "command": self.command.to_dict(),
            "requests": list(self.requests),
            "events": list(self.events),
            "control": ctrl,
            "controller_reset": self.controller_reset,
        }


class CompanionCore:
    """The decision logic (see the module docstring). `controller_factory()` builds the
    controller (anything with `update(t_s, nav, bearing, range, bearing_frame=...)`)."""

    def __init__(
        self,
        settings: CompanionSettings,
        controller_factory: Callable[[], Any],
        n_max_rps: float,
        autopilot: AutopilotConfig | None = None,
        length_m: float = 0.0,
    ) -> None:
        self.settings = settings
        self.length_m = float(length_m)  # the hull: guided turns with way on only beyond it
        self.factory = controller_factory
        self.n_max_rps = float(n_max_rps)
        self.autopilot = autopilot if autopilot is not None else AutopilotConfig()
        self.state = "waiting_autopilot"
        self.controller: Any = None
        self.mode_seen = False
        self.in_failsafe = ""
        self._last_mode_request = -math.inf
        self._last_arm_request = -math.inf
        self._release_left = 0
        self._released_reason = ""
        self.controller_errors = 0

    # --- commands -------------------------------------------------------------------------------

    def stop_command(self) -> Command:
        if self.settings.output == "guided":
            return Command("guided_stop", speed_mps=0.0)
        return self._rc(0.0, 0.0)

    def _rc(self, n_left: float, n_right: float) -> Command:
        rc = rc_override_for(n_left, n_right, self.n_max_rps, self.autopilot)
        return Command(
            "rc",
            steering_pwm_us=rc.steering_pwm_us,
            throttle_pwm_us=rc.throttle_pwm_us,
            motor_left=rc.motor_left,
            motor_right=rc.motor_right,
        )

    def _command_for(self, out: ControlOutput, psi_rad: float) -> tuple[Command, str]:
        if out.phase in STOP_PHASES:
            return self.stop_command(), STOP_PHASES[out.phase]
        if self.settings.output == "guided":
            speed, reason = float(out.u_d_mps), ""
            turn = self.autopilot.guided_turn_speed_mps
            far = out.diagnostics.get("target_range_est_m", 0.0) > self.length_m
            if (speed < turn and far
                    and abs(wrap_angle(out.psi_d_rad - psi_rad)) > GUIDED_TURN_ANGLE_RAD):
                speed, reason = turn, "turning with way on"
            return Command("guided", yaw_cw_rad=psi_to_compass(out.psi_d_rad), speed_mps=speed), reason
        return self._rc(out.propellers.n_left_rps, out.propellers.n_right_rps), ""

    def _release(self, reason: str, events: list[str]) -> CycleOutputs:
        self.state = "released"
        self.controller = None
        events.append(f"released: {reason}")
        self._release_left = self.settings.release_repeats
        return self._released_output(reason, events)

    def _released_output(self, reason: str, events: list[str]) -> CycleOutputs:
        cmd = NO_COMMAND
        if self.settings.output == "thrust" and self._release_left > 0:
            cmd = Command("rc_release")
            self._release_left -= 1
        return CycleOutputs("released", reason, cmd, events=events)

    # --- one period -----------------------------------------------------------------------------

    def step(self, inp: CycleInputs) -> CycleOutputs:
        s = self.settings
        events: list[str] = []
        if self.state == "released":
            return self._released_output(self._released_reason, events)
        if inp.heartbeat_age_s is None:
            return CycleOutputs("waiting_autopilot", "no autopilot heartbeat yet")
        hb_ok = inp.heartbeat_age_s <= s.heartbeat_timeout_s
        nav_ok = inp.nav is not None and inp.nav_age_s is not None and inp.nav_age_s <= s.nav_timeout_s
        ours = inp.mode == s.mode

        if self.state != "active":
            if self.state == "waiting_autopilot":
                self.state = "engaging"
                events.append("autopilot heartbeat")
            if not hb_ok:
                return CycleOutputs("engaging", "autopilot heartbeat lost", events=events)
            if self.mode_seen and not ours:
                self._released_reason = f"mode changed to {mode_name(inp.mode)} before engaging"
                return self._release(self._released_reason, events)
            if ours:
                self.mode_seen = True
            ready = nav_ok and (inp.ekf_ok or s.output == "thrust")
            requests: list[str] = []
            if ours and inp.armed and nav_ok:
                self.state = "active"
                self.in_failsafe = ""
                events.append(f"engaged in {mode_name(s.mode)}")
                return self._active(inp, events, reset=True)
            if not ready:
                reason = "waiting for navigation" if not nav_ok else "waiting for the EKF position"
            elif not ours:
                reason = f"requesting {mode_name(s.mode)}"
                if inp.t_s - self._last_mode_request >= s.request_interval_s:
                    requests.append(f"set_mode:{s.mode}")
                    self._last_mode_request = inp.t_s
            elif s.arm:
                reason = "arming"
                if inp.t_s - self._last_arm_request >= s.request_interval_s:
                    requests.append("arm")
                    self._last_arm_request = inp.t_s
            else:
                reason = "waiting for the operator to arm"
            return CycleOutputs("engaging", reason, requests=requests, events=events)

        # active
        if not hb_ok:
            return self._failsafe(f"no autopilot heartbeat for {inp.heartbeat_age_s:.2f} s", events)
        if not ours:
            self._released_reason = f"mode changed to {mode_name(inp.mode)}"
            return self._release(self._released_reason, events)
        if not inp.armed:
            self._released_reason = "vehicle disarmed"
            return self._release(self._released_reason, events)
        if not nav_ok:
            age = "none" if inp.nav_age_s is None else f"{inp.nav_age_s:.2f} s"
            return self._failsafe(f"navigation stale (age {age})", events)
        return self._active(inp, events, reset=bool(self.in_failsafe))

    def _failsafe(self, reason: str, events: list[str]) -> CycleOutputs:
        if not self.in_failsafe:
            events.append(f"failsafe: {reason}")
        self.in_failsafe = reason
        return CycleOutputs("active", reason, self.stop_command(), events=events)

    def _active(self, inp: CycleInputs, events: list[str], reset: bool) -> CycleOutputs:
        if self.in_failsafe:
            events.append("failsafe cleared")
            self.in_failsafe = ""
        if reset or self.controller is None:
            self.controller = self.factory()
            reset = True
        try:
            out = self.controller.update(
                inp.t_s, inp.nav, inp.target_bearing_rad, inp.target_range_m, bearing_frame="global"
            )
        except Exception as exc:  # noqa: BLE001 -- the loop never raises; the boat stops instead
            self.controller_errors += 1
            self.in_failsafe = f"controller rejected its input: {exc}"
            return CycleOutputs(
                "active", self.in_failsafe, self.stop_command(), events=events, controller_reset=reset
            )
        cmd, reason = self._command_for(out, inp.nav.psi_rad)
        return CycleOutputs("active", reason, cmd, events=events, control=out, controller_reset=reset)

    def shutdown(self) -> Command:
        """The last command when the companion exits: release overrides / stop in GUIDED. Once
        released (thrust), the overrides are released once more: a release never fights the
        operator, it hands the channels back to the transmitter."""
        if self.state == "released" and self.settings.output == "thrust":
            return Command("rc_release")
        if self.state != "active":
            return NO_COMMAND
        self.state = "released"
        self._released_reason = "companion stopped"
        return Command("rc_release") if self.settings.output == "thrust" else self.stop_command()
