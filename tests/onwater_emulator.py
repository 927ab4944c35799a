"""An autopilot emulator for the companion's tests: speaks MAVLink (pymavlink, UDP loopback) like
ArduPilot Rover for the messages the companion uses, around the package's own plant.

- HEARTBEAT at 1 Hz (type surface boat, ArduPilot, custom mode, armed flag); the streams the
  client requests with MAV_CMD_SET_MESSAGE_INTERVAL (ATTITUDE, GLOBAL_POSITION_INT,
  LOCAL_POSITION_NED, EKF_STATUS_REPORT); EKF "constant position" until `ekf_ready_s`.
- MAV_CMD_DO_SET_MODE (GUIDED refused before the EKF is ready), MAV_CMD_COMPONENT_ARM_DISARM,
  PARAM_REQUEST_READ (the parameters of `AutopilotConfig.expected_parameters`).
- GUIDED: SET_POSITION_TARGET_LOCAL_NED as Rover reads it (speed = |(vx, vy)| signed by vx, yaw,
  or yaw rate), capped at `speed_max_mps`, dropped after 3 s; the speed and heading are held by
  the package's PID (`HeadingSpeedController`), which stands in for Rover's controllers.
- MANUAL: RC_CHANNELS_OVERRIDE from system 255 only (0 releases, 65535 ignores; 3 s timeout),
  ArduPilot's pilot input, throttle slew and skid-steer mixer (`onwater.autopilot` forward
  model), servo PWM -> propeller speed through the boat's calibration.
- The plant: `sim.VesselPlant` with the actuator kernel, in an `Environment` (current).
Test hooks: `operator_set_mode`, `silence(heartbeat_s=..., nav_s=...)`, `delay_nav(s, for_s)`.
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from usv_salvage.controller import HeadingSpeedController  # noqa: E402
from usv_salvage.model import actuate_propeller  # noqa: E402
from usv_salvage.onwater.autopilot import AutopilotConfig, pilot_steering_throttle, skid_steer_mix  # noqa: E402
from usv_salvage.onwater.frames import Datum, body_to_ned_velocity, psi_to_compass  # noqa: E402
from usv_salvage.params import ControllerGains, VesselParams  # noqa: E402
from usv_salvage.sim import Environment, VesselPlant  # noqa: E402
from usv_salvage.types import VesselState  # noqa: E402

MAV = mavutil.mavlink
GUIDED, MANUAL, HOLD = 15, 0, 4
STEP_S = 0.05
# Rover's speed controller brakes hard when asked for zero speed; Table 1's speed gain (9) would
# take ~20 s to stop paper-sim from 1.4 m/s, so the emulator's stand-in uses a stiffer one.
GUIDED_GAINS = ControllerGains(k_vp=40.0, k_vi=0.08, k_vd=0.7, k_hp=5.0, k_hi=0.01, k_hd=1.0)


@dataclass
class EmulatorLog:
    t_s: float
    state: VesselState
    n_left_rps: float
    n_right_rps: float
    mode: int


class RoverEmulator(threading.Thread):
    def __init__(
        self,
        vessel: VesselParams,
        initial: VesselState | None = None,
        environment: Environment | None = None,
        datum: Datum | None = None,
        time_scale: float = 10.0,
        autopilot: AutopilotConfig | None = None,
        gains: ControllerGains | None = None,
        speed_max_mps: float = 5.0,
        ekf_ready_s: float = 2.0,
        slew_pct_per_s: float = 100.0,
    ) -> None:
        super().__init__(daemon=True)
        self.vessel = vessel
        self.plant = VesselPlant(vessel)
        self.p = vessel.as_array()
        self.env = environment or Environment()
        self.datum = datum or Datum(59.437, 24.7536)
        self.scale = time_scale
        self.cfg = autopilot or AutopilotConfig()
        self.speed_max = speed_max_mps
        self.ekf_ready_s = ekf_ready_s
        self.slew = slew_pct_per_s
        self.pid = HeadingSpeedController(vessel, gains or GUIDED_GAINS)
        self.x = (initial or VesselState()).as_array()
        self.n = [0.0, 0.0]
        self.mode = MANUAL
        self.armed = False
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
        self.port = self.conn.port.getsockname()[1]
        self.intervals: dict[int, float] = {}
        self._next_send: dict[int, float] = {}
        self._guided: tuple[float, str, float, float] | None = None  # t, kind, speed, yaw|rate
        self._guided_hold_psi = 0.0
        self._rc: dict[int, tuple[float, int]] = {}
        self._thr_prev = 0.0
        self._halt = threading.Event()
        self._lock = threading.Lock()
        self._m0 = time.monotonic()
        self.t = 0.0
        self.silent_hb_until = -1.0
        self.silent_nav_until = -1.0
        self.nav_delay_s = 0.0
        self.nav_delay_until = -1.0
        self.history: list[EmulatorLog] = []
        self.rc_received = 0
        self.guided_received = 0
        self.rc_after: list[float] = []  # times of RC overrides received (for "never fights")
        self.params = {k: float(v) for k, v in self.cfg.expected_parameters().items()}

    # --- clock and hooks -----------------------------------------------------------------------

    def now(self) -> float:
        return (time.monotonic() - self._m0) * self.scale

    def operator_set_mode(self, mode: int) -> None:
        with self._lock:
            self.mode = mode
        self._heartbeat()

    def silence(self, heartbeat_s: float = 0.0, nav_s: float = 0.0) -> None:
        t = self.now()
        self.silent_hb_until = t + heartbeat_s
        self.silent_nav_until = t + nav_s

    def delay_nav(self, delay_s: float, for_s: float) -> None:
        self.nav_delay_s = delay_s
        self.nav_delay_until = self.now() + for_s

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
        self.conn.close()

    def state(self) -> VesselState:
        with self._lock:
            return VesselState.from_array(self.x)

    # --- the loop --------------------------------------------------------------------------------

    def run(self) -> None:
        last_hb = -1.0
        while not self._halt.is_set():
            t = self.now()
            self._receive(t)
            while self.t + STEP_S <= t:
                self._step(STEP_S)
            if t - last_hb >= 1.0:
                self._heartbeat()
                last_hb = t
            self._streams(t)
            time.sleep(0.001)

    def _heartbeat(self) -> None:
        if self.now() < self.silent_hb_until:
            return
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self.conn.mav.heartbeat_send(
            MAV.MAV_TYPE_SURFACE_BOAT, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode, MAV.MAV_STATE_ACTIVE
        )

    def _ekf_ready(self) -> bool:
        return self.t >= self.ekf_ready_s

    def _receive(self, t: float) -> None:
        while True:
            try:
                msg = self.conn.recv_match(blocking=False)
            except Exception:  # noqa: BLE001
                return
            if msg is None:
                return
            kind = msg.get_type()
            if kind == "COMMAND_LONG":
                self._command(msg)
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                self._set_position_target(msg, t)
            elif kind == "RC_CHANNELS_OVERRIDE" and msg.get_srcSystem() == 255:
                self.rc_received += 1
                self.rc_after.append(t)
                for ch in (1, 2, 3, 4, 5, 6, 7, 8):
                    v = getattr(msg, f"chan{ch}_raw")
                    if v == 65535:
                        continue
                    if v == 0:
                        self._rc.pop(ch, None)
                    else:
                        self._rc[ch] = (t, v)
            elif kind == "PARAM_REQUEST_READ":
                name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
                if name in self.params:
                    self.conn.mav.param_value_send(
                        name.encode(), self.params[name], MAV.MAV_PARAM_TYPE_REAL32, len(self.params), 0
                    )

    def _ack(self, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(command, result)

    def _command(self, msg) -> None:
        c = msg.command
        if c == MAV.MAV_CMD_DO_SET_MODE:
            mode = int(msg.param2)
            if mode == GUIDED and not self._ekf_ready():
                self._ack(c, MAV.MAV_RESULT_FAILED)
                return
            with self._lock:
                self.mode = mode
                self._guided = None
            self._ack(c, MAV.MAV_RESULT_ACCEPTED)
            self._heartbeat()
        elif c == MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1 and not self._ekf_ready():
                self._ack(c, MAV.MAV_RESULT_FAILED)
                return
            self.armed = msg.param1 == 1
            self._ack(c, MAV.MAV_RESULT_ACCEPTED)
            self._heartbeat()
        elif c == MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.intervals[int(msg.param1)] = msg.param2 * 1e-6
            self._ack(c, MAV.MAV_RESULT_ACCEPTED)

    def _set_position_target(self, msg, t: float) -> None:
        if self.mode != GUIDED:
            return
        self.guided_received += 1
        m = msg.type_mask
        vel_ignore, acc_ignore = bool(m & 0x38), bool(m & 0x1C0)
        yaw_ignore, rate_ignore = bool(m & 0x400), bool(m & 0x800)
        if vel_ignore or not acc_ignore:
            return
        speed = min(math.hypot(msg.vx, msg.vy), self.speed_max) * (-1.0 if msg.vx < 0 else 1.0)
        if not yaw_ignore and rate_ignore:
            self._guided = (t, "heading", speed, msg.yaw)
        elif yaw_ignore and not rate_ignore:
            with self._lock:
                self._guided_hold_psi = float(self.x[2])
            self._guided = (t, "rate", speed, msg.yaw_rate)

    def _streams(self, t: float) -> None:
        for msg_id, interval in self.intervals.items():
            if interval <= 0 or t < self._next_send.get(msg_id, 0.0):
                continue
            self._next_send[msg_id] = t + interval
            if msg_id == MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
                flags = 0x3F if self._ekf_ready() else 0x80 | 0x01
                self.conn.mav.ekf_status_report_send(flags, 0.1, 0.1, 0.1, 0.1, 0.1)
                continue
            if t < self.silent_nav_until:
                continue
            delay = self.nav_delay_s if t < self.nav_delay_until else 0.0
            with self._lock:
                hist = self.history
                if delay > 0 and hist:
                    idx = max(0, len(hist) - 1 - int(delay / STEP_S))
                    ts, st = hist[idx].t_s, hist[idx].state
                else:
                    ts, st = self.t, VesselState.from_array(self.x)
            ms = int(ts * 1000)
            vn, ve = body_to_ned_velocity(st.u_mps, st.v_mps, st.psi_rad)
            if msg_id == MAV.MAVLINK_MSG_ID_ATTITUDE:
                yaw = math.remainder(psi_to_compass(st.psi_rad), 2 * math.pi)
                self.conn.mav.attitude_send(ms, 0.0, 0.0, yaw, 0.0, 0.0, -st.r_radps)
            elif msg_id == MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                lat, lon = self.datum.to_geodetic(st.x_m, st.y_m)
                hdg = int(math.degrees(psi_to_compass(st.psi_rad)) * 100) % 36000
                self.conn.mav.global_position_int_send(
                    ms,
                    int(round(lat * 1e7)),
                    int(round(lon * 1e7)),
                    0,
                    0,
                    int(round(vn * 100)),
                    int(round(ve * 100)),
                    0,
                    hdg,
                )
            elif msg_id == MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                self.conn.mav.local_position_ned_send(ms, st.y_m, st.x_m, 0.0, vn, ve, 0.0)

    def _step(self, dt: float) -> None:
        with self._lock:
            t = self.t
            cmd = (0.0, 0.0)
            if self.armed and self.mode == GUIDED and self._guided is not None and t - self._guided[0] <= 3.0:
                _t0, kind, speed, value = self._guided
                psi_d = (math.pi / 2 - value) if kind == "heading" else self._guided_hold_psi
                out = self.pid.step(speed, psi_d, float(self.x[3]), float(self.x[2]), dt)
                cmd = (out.n_left_rps, out.n_right_rps)
            elif self.armed and self.mode == GUIDED:
                self.pid.reset()
            elif self.armed and self.mode == MANUAL:
                steer = self._rc_value(self.cfg.steering_channel, t)
                thr = self._rc_value(self.cfg.throttle_channel, t)
                steering, throttle = pilot_steering_throttle(steer, thr, self.cfg)
                limit = self.slew * dt
                limited = min(max(throttle, self._thr_prev - limit), self._thr_prev + limit)
                if (throttle < 0) != (limited < 0) and self.cfg.pilot_steer_type in (0, 2):
                    steering = -steering
                self._thr_prev = limited
                m_l, m_r = skid_steer_mix(steering, limited)
                n_max = self.vessel.n_max_rps
                cmd = (
                    self.cfg.n_for_servo_pwm(
                        self.cfg.servo_pwm_for_motor(m_l, self.cfg.left_reversed), n_max
                    ),
                    self.cfg.n_for_servo_pwm(
                        self.cfg.servo_pwm_for_motor(m_r, self.cfg.right_reversed), n_max
                    ),
                )
            self.n[0] = actuate_propeller(cmd[0], self.n[0], self.p, dt)
            self.n[1] = actuate_propeller(cmd[1], self.n[1], self.p, dt)
            self.x = self.plant.advance(self.x, self.n[0], self.n[1], dt, self.env, self.p)
            self.t = t + dt
            self.history.append(
                EmulatorLog(self.t, VesselState.from_array(self.x), self.n[0], self.n[1], self.mode)
            )

    def _rc_value(self, ch: int, t: float) -> int:
        v = self._rc.get(ch)
        if v is None or t - v[0] > 3.0:
            return self.cfg.rc_trim_us
        return v[1]


def _child(conn, feed_port, target, sender_period_s, form, kw) -> None:
    from onwater_harness import PerceptionSender

    emu = RoverEmulator(**kw)
    conn.send(emu.port)

    def pose():
        s = emu.state()
        return s.x_m, s.y_m, s.psi_rad

    sender = PerceptionSender(
        feed_port, pose, lambda: target.position(emu.t), sender_period_s, form=form, datum=emu.datum
    )
    emu.start()
    sender.start()
    while True:
        name, args = conn.recv()
        if name == "stop":
            sender.stop()
            emu.stop()
            track = [
                (h.t_s, h.state.x_m, h.state.y_m, h.state.psi_rad, h.n_left_rps, h.n_right_rps, h.mode)
                for h in emu.history[::2]
            ]
            conn.send(
                {
                    "track": track,
                    "rc_received": emu.rc_received,
                    "guided_received": emu.guided_received,
                    "rc_after": emu.rc_after,
                    "sent": sender.sent,
                    "mode": emu.mode,
                }
            )
            return
        if name == "t":
            conn.send(emu.t)
        elif name == "mode":
            conn.send((emu.mode, emu.armed))
        elif name == "datagrams":
            sender.extra.extend(args[0])
            conn.send(None)
        elif name == "raw_mavlink":
            for data in args[0]:
                emu.conn.write(data)
            conn.send(None)
        else:
            getattr(emu, name)(*args)
            conn.send(None)


class EmulatorProcess:
    """The emulator and the perception sender in a child process (as an autopilot would be: the
    companion's loop then does not share an interpreter lock with the plant)."""

    def __init__(self, feed_port: int, target, sender_period_s: float, form: str = "polar", **kw) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_child, args=(child, feed_port, target, sender_period_s, form, kw), daemon=True
        )
        self.proc.start()
        self.port = self.conn.recv()
        self.result = None

    def call(self, name: str, *args):
        self.conn.send((name, args))
        return self.conn.recv()

    def stop(self) -> dict:
        if self.result is None:
            self.result = self.call("stop")
            self.proc.join(timeout=10)
        return self.result
