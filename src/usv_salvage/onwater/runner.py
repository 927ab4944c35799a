"""The companion's loop: a fixed control period around `CompanionCore`, with the I/O.

Each period: read what the link and the target feed have received, assemble the own state and
the target observation, run `CompanionCore.step`, send its command, record the period. The
period is kept by sleeping to the next multiple of it; a period whose work ends after its
deadline is counted as missed (and the loop resumes at the next future slot, no burst of
catch-up cycles). Nothing received can raise out of the loop; SIGINT/SIGTERM (or `stop()`)
end it after a last command that releases the RC overrides (thrust) or stops (GUIDED).

Clock (`onwater.clock`, injected): by default monotonic wall time times `time_scale` (1 on a
boat; N for a simulator running N times faster than real time, e.g. ArduPilot SITL with
`--speedup N`), so every period, age and timeout is in the autopilot's seconds; a
`SteppedClock` runs the same loop on simulated time (the tests' lockstep emulator).

With a `TrialPlan` (`onwater.trial`) the loop plays the plan in thrust mode instead of running the
salvage controller, records the identification log, and ends when the plan is done.
"""

from __future__ import annotations

import math
import signal
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usv_salvage.errors import ParameterError
from usv_salvage.onwater.autopilot import AutopilotConfig
from usv_salvage.onwater.boat import CompanionBoat, load_companion_boat
from usv_salvage.onwater.clock import Clock, ScaledClock
from usv_salvage.onwater.core import CompanionCore, CompanionSettings, CycleInputs, CycleOutputs, mode_name
from usv_salvage.onwater.feed import TargetFeed, TargetObservation
from usv_salvage.onwater.frames import Datum, bow_bearing_to_global, local_to_polar, polar_to_local
from usv_salvage.onwater.link import MavlinkLink
from usv_salvage.onwater.navigation import NavigationAssembler
from usv_salvage.onwater.recorder import FORMAT, FlightRecorder
from usv_salvage.onwater.trial import TrialLog, TrialPlan, trial_controller_factory

EKF_POS_HORIZ_ABS = 0x10
EKF_CONST_POS_MODE = 0x80
STREAM_REQUEST_INTERVAL_S = 5.0
SERVO_MAX_AGE_S = 0.5


def controller_factory_for(
    boat: CompanionBoat, trial: TrialPlan | None = None, dt_s: float = 0.1
) -> Callable[[], Any]:
    """Builds the boat's salvage controller (`boat.controller`: the predictive one with its
    `MissionSettings`, derived for the control period `dt_s`, or the published STT with
    `SalvageParams` and the gains), or the trial plan's player."""
    if trial is not None:
        return trial_controller_factory(trial)
    if boat.is_trial_only:
        raise ParameterError("boat", boat.name, "a boat model to build a salvage controller", "companion")
    if boat.controller == "paper":
        from usv_salvage.salvage import PaperSalvageController

        return lambda: PaperSalvageController(boat.vessel, boat.salvage, boat.gains)
    from usv_salvage.salvage import PredictiveSalvageController

    return lambda: PredictiveSalvageController(boat.vessel, boat.salvage, dt_s=dt_s)


def guided_boat(boat: CompanionBoat) -> CompanionBoat:
    """In guided output ArduPilot's own loops turn the desired heading and speed into thrust, so
    the predictive controller's propeller commands do not drive the boat: its settings say so
    (`thrust_applied = False`: no water observed from thrust the boat did not get). The flight
    log records these settings, so replay rebuilds the same controller."""
    if boat.controller != "predictive" or boat.salvage is None or not boat.salvage.thrust_applied:
        return boat
    import dataclasses

    return dataclasses.replace(boat, salvage=dataclasses.replace(boat.salvage, thrust_applied=False))


def controller_meta(boat: CompanionBoat, trial: TrialPlan | None, dt_s: float) -> dict[str, Any]:
    """What the flight log records of the controller: the boat's choice, the class that ran, the
    control period it was derived for and, for the predictive one (not a trial), every derived
    value (replay checks them: a changed derivation shows by name)."""
    if trial is not None:
        from usv_salvage.onwater.trial import TrialController as cls
    elif boat.controller == "paper":
        from usv_salvage.salvage import PaperSalvageController as cls
    else:
        from usv_salvage.salvage import PredictiveSalvageController as cls
    derived = None
    if trial is None and not boat.is_trial_only and boat.controller == "predictive":
        from usv_salvage.salvage.mission import derive

        derived = dict(derive(boat.vessel, boat.salvage, dt_s).values)
    return {
        "controller": None if boat.is_trial_only else boat.controller,
        "controller_class": f"{cls.__module__}.{cls.__qualname__}",
        "controller_dt_s": dt_s,
        "derived_settings": derived,
    }


@dataclass
class RunSummary:
    cycles: int = 0
    missed_deadlines: int = 0
    max_lateness_s: float = 0.0
    max_work_s: float = 0.0
    work_p50_s: float = 0.0  # per-period work (companion seconds; divide by time_scale for wall time)
    work_p99_s: float = 0.0
    state: str = ""
    reason: str = ""
    events: list[tuple[float, str]] = field(default_factory=list)
    feed: dict[str, int] = field(default_factory=dict)
    link_errors: dict[str, int] = field(default_factory=dict)
    nav_rejected: dict[str, int] = field(default_factory=dict)
    commands: dict[str, int] = field(default_factory=dict)
    log: str | None = None
    parameter_mismatches: dict[str, tuple[float, float]] = field(default_factory=dict)
    trial_log: str | None = None
    trial_rows: int = 0
    trial_rows_predicted: int = 0

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["events"] = [[t, e] for t, e in self.events]
        d["parameter_mismatches"] = {k: list(v) for k, v in self.parameter_mismatches.items()}
        return d


class Companion:
    """The MAVLink companion: `Companion(...).run(duration_s)`."""

    def __init__(
        self,
        connect: str | MavlinkLink,
        boat: CompanionBoat | str | Path,
        target: TargetFeed | None,
        settings: CompanionSettings | None = None,
        rate_hz: float = 10.0,
        log_path: str | Path | None = None,
        datum: Datum | None = None,
        time_scale: float = 1.0,
        on_cycle: Callable[[CycleInputs, CycleOutputs], None] | None = None,
        say: Callable[[str], None] | None = None,
        clock: Clock | None = None,
        trial: TrialPlan | None = None,
        trial_log_path: str | Path | None = None,
    ) -> None:
        if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and 0.5 <= rate_hz <= 100.0):
            raise ParameterError("rate_hz", rate_hz, "a control rate in [0.5, 100] Hz", "companion")
        self.settings = settings if settings is not None else CompanionSettings()
        if not isinstance(boat, CompanionBoat):  # a preset or boat dir: the output's default controller
            boat = load_companion_boat(boat, output=self.settings.output)
        self.boat = boat = guided_boat(boat) if self.settings.output == "guided" else boat
        if trial is not None:
            if self.settings.output != "thrust":
                raise ParameterError("output", self.settings.output, "thrust (a trial plan commands the "
                                     "propellers directly)", "companion")
            trial.check_limits(boat.n_max_rps)
        elif boat.is_trial_only:
            raise ParameterError("boat", boat.name, "a boat model (--boat) to run a mission; a trial "
                                 "boat only plays a trial plan", "companion")
        elif trial_log_path is not None:
            raise ParameterError("trial_log_path", str(trial_log_path), "a trial plan to record (--trial)",
                                 "companion")
        elif target is None:
            raise ParameterError("target", None, "a target feed (or a trial plan)", "companion")
        self.period_s = 1.0 / float(rate_hz)
        self.rate_hz = float(rate_hz)
        self.trial = trial
        self.core = CompanionCore(
            self.settings,
            controller_factory_for(boat, trial, self.period_s),
            boat.n_max_rps,
            boat.autopilot,
            boat.vessel.length_m if boat.vessel is not None else 0.0,
        )
        # before the link opens: an autopilot streaming into a link nobody reads slows its
        # streams down (ArduPilot does), and the clock starts after the compilation
        self.warm_up()
        self.clock: Clock = clock if clock is not None else ScaledClock(time_scale)
        self.time_scale = float(self.clock.scale)
        self.link = connect if isinstance(connect, MavlinkLink) else MavlinkLink(connect)
        self.feed = target if target is not None else TargetFeed()
        self.feed.time_scale = self.time_scale
        self.nav = NavigationAssembler(datum)
        self.trial_log_path = Path(trial_log_path) if trial_log_path is not None else None
        self.trial_log: TrialLog | None = None
        self.on_cycle = on_cycle
        self.say = say or (lambda _m: None)
        self.log_path = Path(log_path) if log_path is not None else None
        self.recorder: FlightRecorder | None = None
        self._stop = threading.Event()
        self.stop_reason = ""
        # autopilot state
        self._hb_at: float | None = None
        self._mode: int | None = None
        self._armed = False
        self._ekf_flags: int | None = None
        self._ekf_at = -math.inf
        self._last_streams_request = -math.inf
        self._last_heartbeat_sent = -math.inf
        self.params: dict[str, float] = {}
        self.summary = RunSummary()
        self._target_xy: tuple[float, float] | None = None
        self._last_target_fix = -math.inf
        self._work: list[float] = []
        self._sent: deque[tuple[float, tuple[float, float], tuple[float, float]]] = deque(maxlen=256)
        self._last_row_stamp = -math.inf
        self._trial_start_stamp: float | None = None
        self._servo: deque[tuple[float, int, int]] = deque(maxlen=64)  # autopilot stamp, left, right

    # --- control --------------------------------------------------------------------------------

    def stop(self, reason: str = "stop requested") -> None:
        self.stop_reason = reason
        self._stop.set()

    def _install_signals(self) -> list[tuple[int, Any]]:
        if threading.current_thread() is not threading.main_thread():
            return []
        old = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            old.append((sig, signal.getsignal(sig)))
            signal.signal(sig, lambda s, _f: self.stop(signal.Signals(s).name))
        return old

    def meta(self) -> dict[str, Any]:
        import usv_salvage
        from usv_salvage.vessels import vessel_to_dict

        b = self.boat
        return {
            "format": FORMAT,
            "package_version": getattr(usv_salvage, "__version__", ""),
            "boat": b.name,
            "vessel": None if b.vessel is None else vessel_to_dict(b.vessel),
            "gains": None if b.gains is None else b.gains.to_dict(),
            "salvage": None if b.salvage is None else b.salvage.to_dict(),
            "n_max_rps": b.n_max_rps,
            "autopilot": b.autopilot.to_dict(),
            "settings": self.settings.to_dict(),
            "rate_hz": self.rate_hz,
            "time_scale": self.time_scale,
            **controller_meta(b, self.trial, self.period_s),
            "trial_plan": None if self.trial is None else self.trial.to_rows(),
            "connect": self.link.url,
            "datum": None if self.nav.datum is None else self.nav.datum.__dict__,
        }

    # --- the loop -------------------------------------------------------------------------------

    def warm_up(self) -> None:
        """Build a controller and run it on made-up states, so that nothing is compiled inside the
        timed loop (Numba compiles on first use). Done on construction, before the link opens."""
        from usv_salvage.types import VesselState

        if self.trial is not None:
            return
        ctrl = self.core.factory()
        for k, (b, r) in enumerate(((0.3, 100.0), (0.3, 99.0), (0.3, 20.0))):
            try:
                ctrl.update(0.1 * k, VesselState(), b, r, bearing_frame="global")
            except Exception:  # noqa: BLE001 -- only compilation matters here
                pass

    def run(self, duration_s: float | None = None) -> RunSummary:
        old = self._install_signals()
        if self.log_path is not None:
            self.recorder = FlightRecorder(self.log_path, self.meta())
            self.summary.log = str(self.log_path)
        if self.trial_log_path is not None:
            self.trial_log = TrialLog(self.trial_log_path)
            self.summary.trial_log = str(self.trial_log_path)
        t0 = self.clock.now()
        if self.trial is not None:
            what = "the trial plan"
        else:
            what = "the published STT" if self.boat.controller == "paper" else "the predictive controller"
        self._event(t0, f"flying {what} on {self.boat.name} (output {self.settings.output})")
        k = 0
        s = self.summary
        try:
            while not self._stop.is_set():
                deadline = t0 + (k + 1) * self.period_s
                if duration_s is not None and self.clock.now() - t0 >= duration_s:
                    self.stop_reason = self.stop_reason or "duration reached"
                    break
                start = self.clock.now()
                try:
                    self._cycle(start)
                except Exception as exc:  # noqa: BLE001 -- a bug in I/O code must not kill the loop
                    self.summary.link_errors[f"cycle_{type(exc).__name__}"] = (
                        self.summary.link_errors.get(f"cycle_{type(exc).__name__}", 0) + 1
                    )
                end = self.clock.now()
                s.cycles += 1
                s.max_work_s = max(s.max_work_s, end - start)
                self._work.append(end - start)
                if end > deadline:
                    s.missed_deadlines += 1
                    s.max_lateness_s = max(s.max_lateness_s, end - deadline)
                    k = int(math.floor((end - t0) / self.period_s))
                k += 1
                self.clock.sleep_until(t0 + k * self.period_s)
        finally:
            self._finish()
            for sig, handler in old:
                signal.signal(sig, handler)
        return s

    def _finish(self) -> None:
        cmd = self.core.shutdown()
        now = self.clock.now()
        for _ in range(3):
            self._send(cmd, now)
        if cmd.kind != "none":
            self._event(now, f"exit ({self.stop_reason or 'stopped'}): sent {cmd.kind}")
        s = self.summary
        if self._work:
            w = sorted(self._work)
            s.work_p50_s = w[len(w) // 2]
            s.work_p99_s = w[min(len(w) - 1, int(0.99 * len(w)))]
        s.feed = self.feed.counters()
        s.link_errors.update(dict(self.link.errors))
        s.nav_rejected = dict(self.nav.rejected)
        s.commands = dict(self.link.sent)
        if self.trial_log is not None:
            self.trial_log.close()
            s.trial_rows = self.trial_log.rows
            s.trial_rows_predicted = self.trial_log.predicted_rows
        if self.recorder is not None:
            self.recorder.log(self._t_ns(), "info", f"companion stopped: {self.stop_reason}")
            self.recorder.close()
        self.feed.close()
        self.link.close()

    def _t_ns(self) -> int:
        """Log time stamps: the clock's Unix time (wall time on a boat, simulated in a lockstep test)."""
        return int(round(self.clock.unix_s() * 1e9))

    def _event(self, t_s: float, text: str, level: str = "info") -> None:
        self.summary.events.append((t_s, text))
        self.say(f"[{t_s:8.2f} s] {text}")
        if self.recorder is not None:
            self.recorder.log(self._t_ns(), level, text)

    def _read_link(self, now: float) -> None:
        for msg in self.link.poll():
            try:
                self._handle(msg, now)
            except Exception as exc:  # noqa: BLE001 -- a malformed message is counted, not raised
                key = f"handle_{msg.get_type()}_{type(exc).__name__}"
                self.link.errors[key] += 1

    def _handle(self, msg: Any, now: float) -> None:
        mtype = msg.get_type()
        if mtype == "HEARTBEAT":
            if self.link.from_autopilot(msg):
                self._hb_at = now
                self._mode = int(msg.custom_mode)
                self._armed = bool(msg.base_mode & 128)
            return
        if not self.link.from_autopilot(msg):
            return
        if mtype == "GLOBAL_POSITION_INT":
            self.nav.on_global_position(msg, now)
        elif mtype == "ATTITUDE":
            self.nav.on_attitude(msg, now)
        elif mtype == "LOCAL_POSITION_NED":
            self.nav.on_local_position(msg, now)
        elif mtype == "EKF_STATUS_REPORT":
            self._ekf_flags = int(msg.flags)
            self._ekf_at = now
        elif mtype == "STATUSTEXT":
            self._event(now, f"autopilot: {msg.text}", "warning" if msg.severity <= 4 else "info")
        elif mtype == "COMMAND_ACK" and msg.result != 0:
            self._event(now, f"autopilot refused command {msg.command} (result {msg.result})", "warning")
        elif mtype == "SERVO_OUTPUT_RAW":
            ap = self.boat.autopilot
            left = int(getattr(msg, f"servo{ap.left_servo}_raw"))
            right = int(getattr(msg, f"servo{ap.right_servo}_raw"))
            t_servo = int(msg.time_usec) * 1e-6  # the autopilot's stamp, mapped when used
            if not self._servo or t_servo > self._servo[-1][0]:
                self._servo.append((t_servo, left, right))
        elif mtype == "PARAM_VALUE":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
            self.params[name.rstrip("\x00")] = float(msg.param_value)

    def _target(
        self, obs: TargetObservation | None, now: float, fix: Any
    ) -> tuple[float | None, float | None]:
        """The observation as a global bearing and range from the current position. A bearing/range
        is placed with the pose at the time it was measured (latency compensation)."""
        if obs is not None:
            if obs.is_polar:
                pose = self.nav.pose_at(now - obs.age_s)
                if pose is None:
                    self.feed.reject("no_pose")
                else:
                    x, y, psi = pose
                    b = bow_bearing_to_global(math.radians(obs.bearing_cw_deg), psi)
                    self._target_xy = polar_to_local(x, y, b, obs.range_m)  # type: ignore[arg-type]
            elif self.nav.datum is None:
                self.feed.reject("no_datum")
            else:
                self._target_xy = self.nav.datum.to_local(obs.lat_deg, obs.lon_deg)  # type: ignore[arg-type]
            if fix is not None and self._target_xy is not None and obs is not None:
                b, r = local_to_polar(fix.state.x_m, fix.state.y_m, *self._target_xy)
                return b, r
        return None, None

    def _cycle(self, now: float) -> None:
        self._read_link(now)
        self.feed.poll(self.clock.unix_s())
        if now - self._last_heartbeat_sent >= 1.0:
            self.link.heartbeat()
            self._last_heartbeat_sent = now
        if (
            self.link.target_system is not None
            and now - self._last_streams_request >= STREAM_REQUEST_INTERVAL_S
        ):
            fix_age = None
            f = self.nav.fix(now)
            if f is not None:
                fix_age = now - f.measured_s
            thrust = self.settings.output == "thrust"
            if (
                fix_age is None
                or fix_age > self.settings.nav_timeout_s
                or self._ekf_flags is None
                or (thrust and self.servo_outputs(now) is None)
            ):
                self.link.request_streams(max(self.rate_hz, 5.0), servo=thrust)
            self._last_streams_request = now
            if self.settings.output == "thrust" and self.boat.autopilot.check_parameters and not self.params:
                for name in self.boat.autopilot.expected_parameters():
                    self.link.request_parameter(name)
        fix = self.nav.fix(now)
        obs = self.feed.take()
        bearing, rng = self._target(obs, now, fix)
        ekf_ok = (
            self._ekf_flags is not None
            and now - self._ekf_at <= 5.0
            and bool(self._ekf_flags & EKF_POS_HORIZ_ABS)
            and not self._ekf_flags & EKF_CONST_POS_MODE
        )
        inputs = CycleInputs(
            t_s=now,
            heartbeat_age_s=None if self._hb_at is None else now - self._hb_at,
            mode=self._mode,
            armed=self._armed,
            ekf_ok=ekf_ok,
            nav=None if fix is None else fix.state,
            nav_age_s=None if fix is None else now - fix.measured_s,
            target_bearing_rad=bearing,
            target_range_m=rng,
        )
        out = self.core.step(inputs)
        self._check_parameters(now)
        for request in out.requests:
            if request.startswith("set_mode:"):
                self.link.set_mode(int(request.split(":")[1]))
            elif request == "arm":
                self.link.arm()
        self._send(out.command, now)
        if out.state != self.summary.state or out.reason != self.summary.reason:
            if out.reason != self.summary.reason:
                self._event(
                    now,
                    f"{out.state}: {out.reason or 'controlling'}"
                    f" (mode {mode_name(self._mode)}, {'armed' if self._armed else 'disarmed'})",
                )
            self.summary.state, self.summary.reason = out.state, out.reason
        for e in out.events:
            self._event(now, e)
        self._record(now, inputs, out, obs, fix)
        if self.trial is not None:
            self._trial_rows(inputs, out)
        if self.on_cycle is not None:
            self.on_cycle(inputs, out)
        if out.control is not None and out.control.phase == "trial_done":
            self.stop("trial complete")
        elif self.trial is not None and out.state == "released" and not self._stop.is_set():
            self.stop(f"trial ended: {out.reason}")

    def servo_outputs(self, t_s: float) -> tuple[int, int] | None:
        """The thrust servos' PWM as the autopilot reported it last at or before t_s (companion
        clock), if that report is at most SERVO_MAX_AGE_S older than t_s."""
        t_s = t_s - self.nav.sync.offset_s  # servo reports keep the autopilot's stamps
        for ts, left, right in reversed(self._servo):
            if ts <= t_s + 1e-9:
                return (left, right) if t_s - ts <= SERVO_MAX_AGE_S else None
        return None

    def _trial_rows(self, inputs: CycleInputs, out: CycleOutputs) -> None:
        """Identification-log rows: one per position sample received since the last row (all of
        them, also those a late period reads in a burst), while the plan runs and the companion
        has control. Each row pairs the sample with the servo report at its time and with the
        command in effect then."""
        start = self.core.controller.start.get("t_s") if self.core.controller is not None else None
        if self.trial_log is None or start is None:
            return
        ap, n_max = self.boat.autopilot, self.boat.n_max_rps
        cmd = out.command
        n_cmd = (0.0, 0.0)
        if out.control is not None and cmd.kind == "rc":
            n_cmd = (out.control.propellers.n_left_rps, out.control.propellers.n_right_rps)
        if cmd.kind == "rc":
            predicted_servo = (
                ap.servo_pwm_for_motor(cmd.motor_left, ap.left_reversed),
                ap.servo_pwm_for_motor(cmd.motor_right, ap.right_reversed),
            )
            self._sent.append((inputs.t_s, n_cmd, predicted_servo))
        if out.state != "active":
            return
        offset = self.nav.sync.offset_s
        if self._trial_start_stamp is None:  # rows are timed by the autopilot's clock
            self._trial_start_stamp = start - offset
        for stamp, state in self.nav.states_since(max(self._last_row_stamp, self._trial_start_stamp)):
            self._last_row_stamp = stamp
            t = stamp + offset  # companion clock, to find the command in effect and the servo report
            in_effect = next((c for c in reversed(self._sent) if c[0] <= t + 1e-9), None)
            cmd_n, cmd_servo = (in_effect[1], in_effect[2]) if in_effect else ((0.0, 0.0), None)
            servo = self.servo_outputs(t)
            predicted = servo is None
            if servo is None:
                servo = cmd_servo or (ap.servo_trim_us, ap.servo_trim_us)
            n_applied = (ap.n_for_servo_pwm(servo[0], n_max), ap.n_for_servo_pwm(servo[1], n_max))
            self.trial_log.row(stamp - self._trial_start_stamp, state, n_applied, cmd_n, predicted)

    def _check_parameters(self, now: float) -> None:
        if self.settings.output != "thrust" or not self.boat.autopilot.check_parameters or not self.params:
            return
        expected = self.boat.autopilot.expected_parameters()
        for name, value in expected.items():
            got = self.params.get(name)
            if got is not None and abs(got - value) > 1e-3 and name not in self.summary.parameter_mismatches:
                self.summary.parameter_mismatches[name] = (got, value)
                self._event(
                    now,
                    f"autopilot parameter {name} = {got:g}, the thrust mapping assumes {value:g}",
                    "warning",
                )

    def _send(self, cmd: Any, now: float) -> None:
        ms = int(max(now, 0.0) * 1000) & 0xFFFFFFFF
        ap: AutopilotConfig = self.boat.autopilot
        if cmd.kind == "guided":
            self.link.guided(ms, cmd.yaw_cw_rad, cmd.speed_mps)
        elif cmd.kind == "guided_stop":
            self.link.guided_stop(ms)
        elif cmd.kind == "rc":
            self.link.rc_override(
                {ap.steering_channel: cmd.steering_pwm_us, ap.throttle_channel: cmd.throttle_pwm_us}
            )
        elif cmd.kind == "rc_release":
            self.link.rc_override({ap.steering_channel: 0, ap.throttle_channel: 0})

    def _record(
        self, now: float, inputs: CycleInputs, out: CycleOutputs, obs: TargetObservation | None, fix: Any
    ) -> None:
        if self.recorder is None:
            return
        t_ns = self._t_ns()
        servo = self.servo_outputs(now)
        io = {
            "observation": None if obs is None else obs.to_dict(),
            "target_xy_m": None if self._target_xy is None else list(self._target_xy),
            "feed": self.feed.counters(),
            "missed_deadlines": self.summary.missed_deadlines,
            "velocity_source": None if fix is None else fix.velocity_source,
            "datum": None if self.nav.datum is None else [self.nav.datum.lat_deg, self.nav.datum.lon_deg],
            "servo_us": None if servo is None else list(servo),
        }
        self.recorder.cycle(t_ns, inputs.to_dict(), out.to_dict(), io)
        if fix is not None:
            self.recorder.location("/boat/fix", t_ns, fix.lat_deg, fix.lon_deg, "boat")
            self.recorder.pose(t_ns, fix.state.x_m, fix.state.y_m, fix.state.psi_rad)
        if (
            obs is not None
            and self._target_xy is not None
            and self.nav.datum is not None
            and now - self._last_target_fix >= 1.0
        ):
            self._last_target_fix = now
            lat, lon = self.nav.datum.to_geodetic(*self._target_xy)
            self.recorder.location("/target/fix", t_ns, lat, lon, "target")
