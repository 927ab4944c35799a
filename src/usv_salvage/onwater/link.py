"""The MAVLink link (pymavlink): what the companion sends and how it reads the autopilot.

Connect as the GCS system id 255 (ArduPilot accepts RC overrides only from `MAV_GCS_SYSID`),
send a HEARTBEAT at 1 Hz, request the streams with MAV_CMD_SET_MESSAGE_INTERVAL. The autopilot
is the first system whose HEARTBEAT names an autopilot (not a GCS or companion); HEARTBEATs
forwarded from other systems are ignored. Receiving never raises: a bad frame is pymavlink's
BAD_DATA, counted; any other exception while reading is counted too.
"""

from __future__ import annotations

import os
from collections import Counter
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

MAV = mavutil.mavlink
GCS_SYSTEM_ID = 255
COMPANION_COMPONENT_ID = MAV.MAV_COMP_ID_ONBOARD_COMPUTER
TYPE_MASK_VELOCITY_YAW = 0x9C7  # position, acceleration, yaw rate ignored
TYPE_MASK_VELOCITY_YAW_RATE = 0x5C7  # position, acceleration, yaw ignored
STREAMS = {  # message id -> what it is for
    MAV.MAVLINK_MSG_ID_ATTITUDE: "heading, yaw rate",
    MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: "position",
    MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED: "velocity",
    MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT: "EKF flags",
}
SERVO_STREAM = MAV.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW  # thrust mode: what the mixer puts out
NON_AUTOPILOT_TYPES = {
    MAV.MAV_TYPE_GCS,
    MAV.MAV_TYPE_ONBOARD_CONTROLLER,
    MAV.MAV_TYPE_GIMBAL,
    MAV.MAV_TYPE_ADSB,
    MAV.MAV_TYPE_CAMERA,
}


class MavlinkLink:
    """pymavlink connection plus the few messages the companion uses."""

    def __init__(
        self,
        url: str | Any,
        source_system: int = GCS_SYSTEM_ID,
        source_component: int = COMPANION_COMPONENT_ID,
    ) -> None:
        """`url` as pymavlink names connections, or an open pymavlink `mavfile` (e.g. an in-memory
        port in the tests), which must then have been made with source system 255."""
        from usv_salvage.errors import ParameterError

        if isinstance(url, str):
            try:
                self.conn = mavutil.mavlink_connection(
                    url, source_system=source_system, source_component=source_component, autoreconnect=True
                )
            except Exception as exc:  # noqa: BLE001 -- any failure to open is a clear error
                raise ParameterError(
                    "connect", url, f"a MAVLink connection pymavlink can open ({exc})"
                ) from None
            self.url = url
        else:
            self.conn = url
            self.url = str(getattr(url, "address", type(url).__name__))
        self.target_system: int | None = None
        self.target_component = 1
        self.errors: Counter[str] = Counter()
        self.sent: Counter[str] = Counter()

    @property
    def mav(self) -> Any:
        return self.conn.mav

    def poll(self, max_messages: int = 500) -> list[Any]:
        out = []
        for _ in range(max_messages):
            try:
                msg = self.conn.recv_match(blocking=False)
            except Exception as exc:  # noqa: BLE001 -- reading never raises out of the loop
                self.errors[f"recv_{type(exc).__name__}"] += 1
                break
            if msg is None:
                break
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                self.errors["bad_data"] += 1
                continue
            if mtype == "HEARTBEAT" and self.target_system is None and self.is_autopilot_heartbeat(msg):
                self.target_system = msg.get_srcSystem()
                self.target_component = msg.get_srcComponent()
            out.append(msg)
        return out

    @staticmethod
    def is_autopilot_heartbeat(msg: Any) -> bool:
        return (
            getattr(msg, "autopilot", MAV.MAV_AUTOPILOT_INVALID) != MAV.MAV_AUTOPILOT_INVALID
            and getattr(msg, "type", MAV.MAV_TYPE_GCS) not in NON_AUTOPILOT_TYPES
        )

    def from_autopilot(self, msg: Any) -> bool:
        return (
            self.target_system is not None
            and msg.get_srcSystem() == self.target_system
            and msg.get_srcComponent() == self.target_component
        )

    def _send(self, name: str, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
            self.sent[name] += 1
        except Exception as exc:  # noqa: BLE001 -- a failed write is counted, the loop goes on
            self.errors[f"send_{type(exc).__name__}"] += 1

    def heartbeat(self) -> None:
        self._send(
            "heartbeat",
            self.mav.heartbeat_send,
            MAV.MAV_TYPE_GCS,
            MAV.MAV_AUTOPILOT_INVALID,
            0,
            0,
            MAV.MAV_STATE_ACTIVE,
        )

    def _command(self, name: str, command: int, *params: float) -> None:
        if self.target_system is None:
            return
        p = list(params) + [0.0] * (7 - len(params))
        self._send(
            name, self.mav.command_long_send, self.target_system, self.target_component, command, 0, *p
        )

    def set_mode(self, custom_mode: int) -> None:
        self._command("set_mode", MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def arm(self) -> None:
        self._command("arm", MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def request_streams(self, rate_hz: float, servo: bool = False) -> None:
        ids = list(STREAMS) + ([SERVO_STREAM] if servo else [])
        for msg_id in ids:
            hz = 2.0 if msg_id == MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT else rate_hz
            self._command("message_interval", MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)

    def request_parameter(self, name: str) -> None:
        if self.target_system is None:
            return
        self._send(
            "param_request_read",
            self.mav.param_request_read_send,
            self.target_system,
            self.target_component,
            name.encode(),
            -1,
        )

    def _velocity_target(
        self, time_boot_ms: int, type_mask: int, vx_mps: float, yaw_rad: float, yaw_rate_radps: float
    ) -> None:
        """SET_POSITION_TARGET_LOCAL_NED with a forward velocity and a yaw or a yaw rate (the
        type mask says which; position and acceleration are ignored)."""
        if self.target_system is None:
            return
        ignored_xyz = (0.0, 0.0, 0.0)
        self._send(
            "set_position_target_local_ned",
            self.mav.set_position_target_local_ned_send,
            time_boot_ms,
            self.target_system,
            self.target_component,
            MAV.MAV_FRAME_LOCAL_NED,
            type_mask,
            *ignored_xyz,  # position
            vx_mps,
            0.0,
            0.0,
            *ignored_xyz,  # acceleration
            yaw_rad,
            yaw_rate_radps,
        )

    def guided(self, time_boot_ms: int, yaw_cw_rad: float, speed_mps: float) -> None:
        """Heading (compass) and signed speed: Rover's speed is |(vx, vy)|, reverse if vx < 0."""
        self._velocity_target(time_boot_ms, TYPE_MASK_VELOCITY_YAW, speed_mps, yaw_cw_rad, 0.0)

    def guided_stop(self, time_boot_ms: int) -> None:
        """Zero speed and zero turn rate."""
        self._velocity_target(time_boot_ms, TYPE_MASK_VELOCITY_YAW_RATE, 0.0, 0.0, 0.0)

    def rc_override(self, channels: dict[int, int]) -> None:
        """Override RC channels 1-8 (0 releases a channel; the others are left alone)."""
        if self.target_system is None:
            return
        ch = [65535] * 8
        for number, pwm in channels.items():
            ch[number - 1] = int(pwm)
        self._send(
            "rc_channels_override",
            self.mav.rc_channels_override_send,
            self.target_system,
            self.target_component,
            *ch,
        )

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # noqa: BLE001
            pass
