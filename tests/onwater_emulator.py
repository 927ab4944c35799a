"""An autopilot emulator for the companion's tests: speaks MAVLink (pymavlink) like ArduPilot Rover
for the messages the companion uses, around the package's own plant.

- HEARTBEAT at 1 Hz (type surface boat, ArduPilot, custom mode, armed flag); the streams the
  client requests with MAV_CMD_SET_MESSAGE_INTERVAL (ATTITUDE, GLOBAL_POSITION_INT,
  LOCAL_POSITION_NED, EKF_STATUS_REPORT, SERVO_OUTPUT_RAW); EKF "constant position" until
  `ekf_ready_s`.
- MAV_CMD_DO_SET_MODE (GUIDED refused before the EKF is ready), MAV_CMD_COMPONENT_ARM_DISARM,
  PARAM_REQUEST_READ (the parameters of `AutopilotConfig.expected_parameters`, overridable).
- GUIDED: SET_POSITION_TARGET_LOCAL_NED as Rover reads it (speed = |(vx, vy)| signed by vx, yaw,
  or yaw rate), capped at `speed_max_mps`, dropped after 3 s; the speed and heading are held by
  the package's PID (`HeadingSpeedController`), which stands in for Rover's controllers.
- MANUAL: RC_CHANNELS_OVERRIDE from system 255 only (0 releases, 65535 ignores; 3 s timeout),
  ArduPilot's pilot input, throttle slew (`MOT_SLEWRATE`, %/s) and skid-steer mixer
  (`onwater.autopilot` forward model), servo PWM -> propeller speed through the calibration.
- The plant: `sim.VesselPlant` with the actuator kernel, in an `Environment` (current).

Two ways to run it:
- lockstep (`LockstepWorld`, what the tests use): emulator, perception sender and companion share
  one simulated clock (`onwater.clock.SteppedClock`) and an in-memory MAVLink byte pipe
  (`memory_link_pair`); `world.advance(t)` runs the emulator to t. A deterministic simulation,
  the same run whatever the load on the machine.
- real time (`EmulatorProcess`): the emulator in a child process on a UDP port, paced by the wall
  clock, for the CLI (a separate process).
Test hooks, at a simulated time with `emu.at(t, name, *args)`: `operator_set_mode`,
`silence(heartbeat_s, nav_s)`, `delay_nav(delay_s, for_s)`, `raw_mavlink(chunks)`.
"""

from __future__ import annotations

import heapq
import math
import os
import threading
import time
from collections import deque
from dataclasses import dataclass

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from usv_salvage.controller import HeadingSpeedController  # noqa: E402
from usv_salvage.model import actuate_propeller  # noqa: E402
from usv_salvage.onwater.autopilot import (  # noqa: E402
    AutopilotConfig,
    pilot_steering_throttle,
    skid_steer_mix,
)
from usv_salvage.onwater.clock import SteppedClock  # noqa: E402
from usv_salvage.onwater.feed import TargetFeed  # noqa: E402
from usv_salvage.onwater.frames import (  # noqa: E402
    Datum,
    body_to_ned_velocity,
    global_to_bow_bearing,
    local_to_polar,
    psi_to_compass,
)
from usv_salvage.params import ControllerGains  # noqa: E402
from usv_salvage.sim import Environment, VesselPlant  # noqa: E402
from usv_salvage.types import VesselState  # noqa: E402
from usv_salvage.vessels import Vessel  # noqa: E402

MAV = mavutil.mavlink
GUIDED, MANUAL, HOLD = 15, 0, 4
STEP_S = 0.05
# Rover's speed controller brakes hard when asked for zero speed; Table 1's speed gain (9) would
# take ~20 s to stop paper-sim from 1.4 m/s, so the emulator's stand-in uses a stiffer one.
GUIDED_GAINS = ControllerGains(k_vp=40.0, k_vi=0.08, k_vd=0.7, k_hp=5.0, k_hi=0.01, k_hd=1.0)


class MemoryPort(mavutil.mavfile):
    """One end of an in-memory byte pipe that pymavlink reads and writes like a serial port."""

    def __init__(self, rx: bytearray, tx: bytearray, name: str, source_system: int, source_component: int):
        self.rx, self.tx = rx, tx
        super().__init__(None, name, source_system=source_system, source_component=source_component,
                         input=False)

    def recv(self, n=None):
        n = len(self.rx) if n is None else min(n, len(self.rx))
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def write(self, buf):
        self.tx.extend(buf)
        return len(buf)

    def close(self):
        pass


def memory_link_pair() -> tuple[MemoryPort, MemoryPort]:
    """(companion end as system 255, autopilot end as system 1 component 1)."""
    a, b = bytearray(), bytearray()
    return MemoryPort(a, b, "memory:companion", 255, MAV.MAV_COMP_ID_ONBOARD_COMPUTER), MemoryPort(
        b, a, "memory:autopilot", 1, 1
    )


@dataclass
class EmulatorLog:
    t_s: float
    state: VesselState
    n_left_rps: float
    n_right_rps: float
    mode: int


class RoverEmulator:
    """The autopilot and the boat, advanced in simulated time by `advance_to(t)`."""

    def __init__(
        self,
        vessel: Vessel,
        conn,
        initial: VesselState | None = None,
        environment: Environment | None = None,
        datum: Datum | None = None,
        autopilot: AutopilotConfig | None = None,
        gains: ControllerGains | None = None,
        speed_max_mps: float = 5.0,
        ekf_ready_s: float = 2.0,
        slew_pct_per_s: float = 0.0,
        params: dict[str, float] | None = None,
    ) -> None:
        self.vessel = vessel
        self.conn = conn
        self.plant = VesselPlant(vessel)
        self.p = vessel.as_array()
        self.env = environment or Environment()
        self.datum = datum or Datum(59.437, 24.7536)
        self.cfg = autopilot or AutopilotConfig()
        self.speed_max = speed_max_mps
        self.ekf_ready_s = ekf_ready_s
        self.slew = slew_pct_per_s
        self.pid = HeadingSpeedController(vessel, gains or GUIDED_GAINS)
        self.x = (initial or VesselState()).as_array()
        self.n = [0.0, 0.0]
        self.servo_us = (float(self.cfg.servo_trim_us), float(self.cfg.servo_trim_us))
        self.mode = MANUAL
        self.armed = False
        self.intervals: dict[int, float] = {}
        self._next_send: dict[int, float] = {}
        self._next_hb = 0.0
        self._guided: tuple[float, str, float, float] | None = None  # t, kind, speed, yaw|rate
        self._guided_hold_psi = 0.0
        self._rc: dict[int, tuple[float, int]] = {}
        self._thr_prev = 0.0
        self._events: list[tuple[float, int, str, tuple]] = []
        self._seq = 0
        self.t = 0.0
        self._steps = 0  # t = steps * STEP_S (no accumulated rounding)
        self.silent_hb_until = -1.0
        self.silent_nav_until = -1.0
        self.nav_delay_s = 0.0
        self.nav_delay_until = -1.0
        self.history: deque[EmulatorLog] = deque(maxlen=100_000)
        self.rc_received = 0
        self.guided_received = 0
        self.rc_times: list[float] = []  # when RC overrides arrived (sim time)
        self.guided_times: list[float] = []
        self.on_step = None  # callback(t_s, emulator) after each plant step
        self.params = {k: float(v) for k, v in self.cfg.expected_parameters().items()}
        self.params.update(params or {})

    # --- hooks -----------------------------------------------------------------------------------

    def at(self, t_s: float, name: str, *args) -> None:
        """Run hook `name(*args)` when the simulated time reaches t_s."""
        self._seq += 1
        heapq.heappush(self._events, (t_s, self._seq, name, args))

    def operator_set_mode(self, mode: int) -> None:
        self.mode = mode
        self._heartbeat()

    def silence(self, heartbeat_s: float = 0.0, nav_s: float = 0.0) -> None:
        self.silent_hb_until = self.t + heartbeat_s
        self.silent_nav_until = self.t + nav_s

    def delay_nav(self, delay_s: float, for_s: float) -> None:
        self.nav_delay_s = delay_s
        self.nav_delay_until = self.t + for_s

    def call(self, fn, *args) -> None:
        """Any callable, at a scheduled time (e.g. a datagram delivered to the feed)."""
        fn(*args)

    def raw_mavlink(self, chunks) -> None:
        for data in chunks:
            self.conn.write(data)

    def state(self) -> VesselState:
        return VesselState.from_array(self.x)

    # --- simulated time ----------------------------------------------------------------------------

    def advance_to(self, t_s: float) -> None:
        while self.t + STEP_S <= t_s + 1e-9:
            self._receive()
            while self._events and self._events[0][0] <= self.t + 1e-9:
                _t, _k, name, args = heapq.heappop(self._events)
                getattr(self, name)(*args)
            self._step(STEP_S)
            if self.on_step is not None:
                self.on_step(self.t, self)
            if self.t >= self._next_hb - 1e-9:
                self._heartbeat()
                self._next_hb = self.t + 1.0
            self._streams()

    def _heartbeat(self) -> None:
        if self.t < self.silent_hb_until:
            return
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self.conn.mav.heartbeat_send(
            MAV.MAV_TYPE_SURFACE_BOAT, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode, MAV.MAV_STATE_ACTIVE
        )

    def _ekf_ready(self) -> bool:
        return self.t >= self.ekf_ready_s

    def _receive(self) -> None:
        t = self.t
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
                self.rc_times.append(t)
                for ch in range(1, 9):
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
        self.guided_times.append(t)
        m = msg.type_mask
        vel_ignore, acc_ignore = bool(m & 0x38), bool(m & 0x1C0)
        yaw_ignore, rate_ignore = bool(m & 0x400), bool(m & 0x800)
        if vel_ignore or not acc_ignore:
            return
        speed = min(math.hypot(msg.vx, msg.vy), self.speed_max) * (-1.0 if msg.vx < 0 else 1.0)
        if not yaw_ignore and rate_ignore:
            self._guided = (t, "heading", speed, msg.yaw)
        elif yaw_ignore and not rate_ignore:
            self._guided_hold_psi = float(self.x[2])
            self._guided = (t, "rate", speed, msg.yaw_rate)

    def _streams(self) -> None:
        t = self.t
        for msg_id, interval in self.intervals.items():
            if interval <= 0 or t < self._next_send.get(msg_id, 0.0) - 1e-9:
                continue
            self._next_send[msg_id] = t + interval
            if msg_id == MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
                flags = 0x3F if self._ekf_ready() else 0x80 | 0x01
                self.conn.mav.ekf_status_report_send(flags, 0.1, 0.1, 0.1, 0.1, 0.1)
                continue
            if msg_id == MAV.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
                pwm = [0] * 16
                pwm[self.cfg.left_servo - 1] = int(self.servo_us[0])
                pwm[self.cfg.right_servo - 1] = int(self.servo_us[1])
                self.conn.mav.servo_output_raw_send(int(t * 1e6), 0, *pwm)
                continue
            if t < self.silent_nav_until:
                continue
            delay = self.nav_delay_s if t < self.nav_delay_until else 0.0
            hist = self.history
            if delay > 0 and hist:
                idx = max(0, len(hist) - 1 - int(round(delay / STEP_S)))
                ts, st = hist[idx].t_s, hist[idx].state
            else:
                ts, st = self.t, VesselState.from_array(self.x)
            ms = int(round(ts * 1000))
            vn, ve = body_to_ned_velocity(st.u_mps, st.v_mps, st.psi_rad)
            if msg_id == MAV.MAVLINK_MSG_ID_ATTITUDE:
                yaw = math.remainder(psi_to_compass(st.psi_rad), 2 * math.pi)
                self.conn.mav.attitude_send(ms, 0.0, 0.0, yaw, 0.0, 0.0, -st.r_radps)
            elif msg_id == MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                lat, lon = self.datum.to_geodetic(st.x_m, st.y_m)
                hdg = int(math.degrees(psi_to_compass(st.psi_rad)) * 100) % 36000
                self.conn.mav.global_position_int_send(
                    ms, int(round(lat * 1e7)), int(round(lon * 1e7)), 0, 0,
                    int(round(vn * 100)), int(round(ve * 100)), 0, hdg,
                )
            elif msg_id == MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                self.conn.mav.local_position_ned_send(ms, st.y_m, st.x_m, 0.0, vn, ve, 0.0)

    def _step(self, dt: float) -> None:  # dt = STEP_S
        t = self.t
        cmd = (0.0, 0.0)
        trim = float(self.cfg.servo_trim_us)
        self.servo_us = (trim, trim)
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
            limited = throttle
            if self.slew > 0:
                limit = self.slew * dt
                limited = min(max(throttle, self._thr_prev - limit), self._thr_prev + limit)
            if (throttle < 0) != (limited < 0) and self.cfg.pilot_steer_type in (0, 2):
                steering = -steering
            self._thr_prev = limited
            m_l, m_r = skid_steer_mix(steering, limited)
            cfg, n_max = self.cfg, self.vessel.n_max_rps
            self.servo_us = (cfg.servo_pwm_for_motor(m_l, cfg.left_reversed),
                             cfg.servo_pwm_for_motor(m_r, cfg.right_reversed))
            cmd = (cfg.n_for_servo_pwm(self.servo_us[0], n_max), cfg.n_for_servo_pwm(self.servo_us[1], n_max))
        self.n[0] = actuate_propeller(cmd[0], self.n[0], self.p, dt)
        self.n[1] = actuate_propeller(cmd[1], self.n[1], self.p, dt)
        self.x = self.plant.advance(self.x, self.n[0], self.n[1], dt, self.env, self.p)
        self._steps += 1
        self.t = self._steps * STEP_S
        state = VesselState.from_array(self.x)
        self.history.append(EmulatorLog(self.t, state, self.n[0], self.n[1], self.mode))

    def _rc_value(self, ch: int, t: float) -> int:
        v = self._rc.get(ch)
        if v is None or t - v[0] > 3.0:
            return self.cfg.rc_trim_us
        return v[1]


class QueueTargetFeed(TargetFeed):
    """A `TargetFeed` whose datagrams arrive through `deliver(bytes)` (the UDP feed's parsing path
    without a socket), for the lockstep tests."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.queue: deque[bytes] = deque()

    def deliver(self, data: bytes) -> None:
        self.queue.append(bytes(data))

    def poll(self, now_unix_s: float) -> int:
        n = 0
        while self.queue:
            self.submit(self.queue.popleft(), now_unix_s)
            n += 1
        return n


def target_datagram(pose, target_xy, time_s: float, form: str = "polar", datum: Datum | None = None) -> bytes:
    """What a camera on the boat would send: bearing clockwise from the bow and range from the true
    pose (x, y, psi), or the target's lat/lon."""
    import json

    x, y, psi = pose
    xt, yt = target_xy
    if form == "polar":
        b, r = local_to_polar(x, y, xt, yt)
        obj = {"time_s": time_s, "bearing_deg": math.degrees(global_to_bow_bearing(b, psi)), "range_m": r}
    else:
        lat, lon = datum.to_geodetic(xt, yt)
        obj = {"time_s": time_s, "lat_deg": lat, "lon_deg": lon}
    return json.dumps(obj).encode()


class LockstepWorld:
    """Emulator + simulated perception + the clock the companion runs on (see the module docstring).

    `target` is a `sim.TargetMotion` (or anything with `position(t)`); the perception sends one
    datagram every `sender_period_s` of simulated time, stamped with the clock's Unix time."""

    def __init__(self, vessel: Vessel, target=None, sender_period_s: float = 0.1, form: str = "polar",
                 feed: QueueTargetFeed | None = None, **emulator_kw) -> None:
        self.companion_port, port = memory_link_pair()
        self.emu = RoverEmulator(vessel, port, **emulator_kw)
        self.clock = SteppedClock(self.advance)
        self.feed = feed if feed is not None else QueueTargetFeed()
        self.target = target
        self.form = form
        self.sender_period_s = sender_period_s
        self._next_send = 0.0
        self.sent = 0
        self.emu.on_step = self._perceive

    def advance(self, t_s: float) -> None:
        self.emu.advance_to(t_s)

    def _perceive(self, t: float, emu: RoverEmulator) -> None:
        if self.target is None or t < self._next_send - 1e-9:
            return
        self._next_send = t + self.sender_period_s
        s = emu.state()
        self.feed.deliver(target_datagram((s.x_m, s.y_m, s.psi_rad), self.target.position(t),
                                          self.clock.epoch_unix_s + t, self.form, emu.datum))
        self.sent += 1

    def track(self):
        """[(t, x, y, psi, xt, yt)] ground truth, every emulator step."""
        return [(h.t_s, h.state.x_m, h.state.y_m, h.state.psi_rad, *self.target.position(h.t_s))
                for h in self.emu.history]


# --- real time, in a child process (for the CLI) ---------------------------------------------------


def _child(conn, feed_port, target, sender_period_s, form, time_scale, kw) -> None:
    from onwater_harness import PerceptionSender

    udp = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
    emu = RoverEmulator(kw.pop("vessel"), udp, **kw)
    conn.send(udp.port.getsockname()[1])
    lock = threading.Lock()
    halt = threading.Event()

    def pose():
        with lock:
            s = emu.state()
        return s.x_m, s.y_m, s.psi_rad

    def pace():
        m0 = time.monotonic()
        while not halt.is_set():
            with lock:
                emu.advance_to((time.monotonic() - m0) * time_scale)
            time.sleep(0.002)

    sender = PerceptionSender(feed_port, pose, lambda: target.position(emu.t), sender_period_s,
                              form=form, datum=emu.datum)
    pacer = threading.Thread(target=pace, daemon=True)
    pacer.start()
    sender.start()
    while True:
        name, args = conn.recv()
        if name == "stop":
            sender.stop()
            halt.set()
            pacer.join(timeout=5)
            udp.close()
            conn.send({"rc_received": emu.rc_received, "guided_received": emu.guided_received,
                       "sent": sender.sent, "mode": emu.mode})
            return
        with lock:
            if name == "t":
                conn.send(emu.t)
            elif name == "mode":
                conn.send((emu.mode, emu.armed))
            else:
                getattr(emu, name)(*args)
                conn.send(None)


class EmulatorProcess:
    """The emulator and a UDP perception sender in a child process, paced by the wall clock times
    `time_scale` (as an autopilot would be: a separate process the CLI talks to over UDP)."""

    def __init__(self, feed_port: int, target, sender_period_s: float, form: str = "polar",
                 time_scale: float = 1.0, **kw) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_child, args=(child, feed_port, target, sender_period_s, form, time_scale, kw), daemon=True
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


def main(argv=None) -> int:
    """A desk demo and the README's replay figure: the companion against the lockstep emulator
    (paper-sim, a target drifting with a 0.2 m/s current; the boat's controller unless
    --controller), writing a flight log.

        python tests/onwater_emulator.py run.mcap --output guided --duration-s 150
        usv-salvage replay run.mcap
    """
    import argparse
    import math as _m

    from onwater_harness import capture_figures
    from usv_salvage.onwater import Companion, CompanionSettings, load_companion_boat
    from usv_salvage.sim import TargetMotion

    ap = argparse.ArgumentParser(description=main.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log")
    ap.add_argument("--output", choices=("guided", "thrust"), default="guided")
    ap.add_argument("--duration-s", type=float, default=150.0)
    ap.add_argument("--boat", default="paper-sim")
    ap.add_argument("--controller", choices=("predictive", "paper"), default=None)
    args = ap.parse_args(argv)
    boat = load_companion_boat(args.boat, args.controller)
    current = Environment.from_current(0.2, _m.pi / 4)
    target = TargetMotion(30.0, 12.0, current.current_x_mps, current.current_y_mps)
    world = LockstepWorld(boat.vessel, target, initial=VesselState(), environment=current,
                          autopilot=boat.autopilot)
    comp = Companion(world.companion_port, boat, world.feed, CompanionSettings(output=args.output, arm=True),
                     log_path=args.log, clock=world.clock)
    s = comp.run(args.duration_s)
    fig = capture_figures(world.track(), boat.salvage.workspace_radius_m)
    first = "none" if fig.first_capture_s is None else f"{fig.first_capture_s:.1f} s"
    print(f"{s.cycles} periods ({boat.controller} controller); ground truth: first capture {first}, "
          f"final distance {fig.final_distance_m:.2f} m, captured at the end: {fig.captured_at_end}; "
          f"log: {args.log}")
    return 0


if __name__ == "__main__":
    import sys as _sys

    _sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    raise SystemExit(main())
