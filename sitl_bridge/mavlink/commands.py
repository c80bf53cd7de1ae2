"""COMMAND_LONG / COMMAND_INT (and SET_MODE) as ArduPilot Rover and PX4 answer them.

Every command gets a COMMAND_ACK addressed to its sender; a command the autopilot does not know
gets MAV_RESULT_UNSUPPORTED, never silence. Refusals follow the firmware: ArduPilot answers a
failed arm or mode change with MAV_RESULT_FAILED, PX4 with MAV_RESULT_DENIED, each with a
STATUSTEXT saying why ("PreArm: ...", "Arming denied: ...").
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from companion.frames import GeoPoint
from sitl_bridge.mavlink import telemetry
from sitl_bridge.mavlink.mission import Reply
from sitl_bridge.mavlink.modes import Flavour, Role, mode_for_role
from sitl_bridge.mavlink.streams import Scheduler

if TYPE_CHECKING:
    from sitl_bridge.mavlink.autopilot import Autopilot

__all__ = ["autopilot_version", "handle", "set_mode_message"]

log = logging.getLogger(__name__)

ARM_FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: arm/disarm without checks

# Data stream groups of REQUEST_DATA_STREAM as ArduPilot fills them (GCS_Common.cpp).
DATA_STREAMS: dict[int, tuple[str, ...]] = {
    mav.MAV_DATA_STREAM_RAW_SENSORS: ("RAW_IMU", "SCALED_IMU"),
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (
        "SYS_STATUS",
        "MISSION_CURRENT",
        "GPS_RAW_INT",
        "EXTENDED_SYS_STATE",
    ),
    mav.MAV_DATA_STREAM_RC_CHANNELS: ("SERVO_OUTPUT_RAW",),
    mav.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mav.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mav.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav.MAV_DATA_STREAM_EXTRA3: ("BATTERY_STATUS", "SYSTEM_TIME", "HIGHRES_IMU"),
}

_VERSION = {  # (major, minor, patch): ArduPilot Rover 4.5.7, PX4 1.15.0
    Flavour.ARDUPILOT: (4, 5, 7),
    Flavour.PX4: (1, 15, 0),
}


def autopilot_version(flavour: Flavour) -> mav.MAVLink_message:
    caps = (
        mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
        | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | (
            mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
            if flavour is Flavour.ARDUPILOT
            else mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        )
    )
    major, minor, patch = _VERSION[flavour]
    sw = (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_OFFICIAL
    return mav.MAVLink_autopilot_version_message(
        caps, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x414E41434C45544F, [0] * 18
    )


def _ack(msg: mav.MAVLink_message, command: int, result: int) -> Reply:
    return Reply(
        mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
    )


def _refused(ap: Autopilot) -> int:
    return mav.MAV_RESULT_FAILED if ap.flavour is Flavour.ARDUPILOT else mav.MAV_RESULT_DENIED


def _position(msg: mav.MAVLink_message) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_m) of a command: COMMAND_INT x/y in degE7, COMMAND_LONG degrees."""
    if msg.get_type() == "COMMAND_INT":
        return msg.x * 1e-7, msg.y * 1e-7, msg.z
    return msg.param5, msg.param6, msg.param7


def _int(value: float, default: int = 0) -> int:
    """A whole-number command parameter; NaN (PX4 clients' "unused") reads as `default`."""
    return default if not math.isfinite(value) else round(value)


def _params(msg: mav.MAVLink_message) -> tuple[float, ...]:
    return (msg.param1, msg.param2, msg.param3, msg.param4)


def _arm(ap: Autopilot, msg: mav.MAVLink_message, scheduler: Scheduler) -> list[Reply]:
    p1, p2, _, _ = _params(msg)
    force = _int(p2) == ARM_FORCE_MAGIC
    if p1 == 0.0:
        ap.disarm()
        return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]
    if p1 != 1.0:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    failure = None if force else ap.prearm_failure()
    if failure is not None:
        prefix = "PreArm: " if ap.flavour is Flavour.ARDUPILOT else "Arming denied: "
        return [
            ap.text(mav.MAV_SEVERITY_CRITICAL, prefix + failure),
            _ack(msg, msg.command, _refused(ap)),
        ]
    ap.arm()
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _custom_from_command(ap: Autopilot, msg: mav.MAVLink_message) -> int:
    _, p2, p3, _ = _params(msg)
    if ap.flavour is Flavour.PX4:
        # PX4: param2 main mode, param3 sub mode (commander's DO_SET_MODE handling).
        return (_int(p2) << 16) | (_int(p3) << 24)
    return _int(p2)


def _do_set_mode(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    if not _int(msg.param1) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    reason = ap.set_mode_custom(_custom_from_command(ap, msg))
    if reason is not None:
        return [
            ap.text(mav.MAV_SEVERITY_WARNING, f"Mode change failed: {reason}"),
            _ack(msg, msg.command, _refused(ap)),
        ]
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def set_mode_message(ap: Autopilot, msg: mav.MAVLink_message) -> list[Reply]:
    """SET_MODE (message 11): both firmwares answer with a COMMAND_ACK for command 11."""
    if msg.target_system not in (0, 1):
        return []
    reason = ap.set_mode_custom(msg.custom_mode)
    result = mav.MAV_RESULT_ACCEPTED if reason is None else _refused(ap)
    return [_ack(msg, mav.MAVLINK_MSG_ID_SET_MODE, result)]


def _mission_start(ap: Autopilot, msg: mav.MAVLink_message, s: Scheduler) -> list[Reply]:
    first = _int(msg.param1)
    reason = ap.set_mode(mode_for_role(ap.flavour, Role.AUTO))
    if reason is not None:
        return [
            ap.text(mav.MAV_SEVERITY_WARNING, f"Mission start failed: {reason}"),
            _ack(msg, msg.command, _refused(ap)),
        ]
    if first > 0:
        ap.missions.set_current(first)
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _request_message(ap: Autopilot, msg: mav.MAVLink_message, s: Scheduler) -> list[Reply]:
    msg_id = _int(msg.param1)
    if msg.command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        msg_id = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
    if msg_id == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        version = Reply(autopilot_version(ap.flavour))
        return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED), version]
    name = mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else None
    if name not in telemetry.streamable() or ap.snapshot is None:
        return [_ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    built = telemetry.build(name, ap.snapshot)
    if built is None:
        return [_ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED), Reply(built)]


def _set_interval(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    msg_id, interval_us = _int(msg.param1), msg.param2
    name = mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else None
    if name not in telemetry.streamable():
        return [_ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    if interval_us == 0:
        sch.set_rate(name, None)
    elif interval_us < 0:
        sch.set_rate(name, 0.0)
    else:
        sch.set_rate(name, 1e6 / interval_us)
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _get_interval(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    msg_id = _int(msg.param1)
    name = mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else None
    if name not in telemetry.streamable():
        return [_ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    rate = sch.rate_hz(name)
    interval_us = round(1e6 / rate) if rate > 0 else -1
    return [
        _ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED),
        Reply(mav.MAVLink_message_interval_message(msg_id, interval_us)),
    ]


def _set_servo(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    """GCS_MAVLINK::handle_servorelay_message: MAV_RESULT_FAILED unless
    AP_ServoRelayEvents::do_set_servo takes it (an output that exists, with no function, an RC
    passthrough or one of a few aux functions; else "Channel n is already in use")."""
    channel, pwm = _int(msg.param1), _int(msg.param2)
    if ap.flavour is not Flavour.ARDUPILOT:
        return [_ack(msg, msg.command, mav.MAV_RESULT_UNSUPPORTED)]
    if not 1 <= channel <= 16:
        return [_ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    if not 0 <= pwm <= 3000:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    if not ap.set_servo(channel, pwm):
        text = f"ServoRelayEvent: Channel {channel} is already in use"
        return [ap.text(mav.MAV_SEVERITY_INFO, text), _ack(msg, msg.command, mav.MAV_RESULT_FAILED)]
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _set_actuator(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    if ap.flavour is not Flavour.PX4:
        return [_ack(msg, msg.command, mav.MAV_RESULT_UNSUPPORTED)]
    values = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6)
    if _int(msg.param7) != 0 or any(not math.isnan(v) and not -1.0 <= v <= 1.0 for v in values):
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    for i, v in enumerate(values):
        if not math.isnan(v):  # NaN: leave that actuator as it is
            ap.actuator[i] = v
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _reposition(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    lat, lon, alt = _position(msg)
    if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 or abs(lon) > 180:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    change_mode = _int(msg.param2) & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    if ap.mode.role is not Role.GUIDED and not change_mode and ap.flavour is Flavour.ARDUPILOT:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    ap.set_mode(mode_for_role(ap.flavour, Role.GUIDED))
    ap.guided_target = GeoPoint(lat, lon, alt if math.isfinite(alt) else ap.home.alt_m)
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _set_home(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    if msg.param1 == 1.0:
        if ap.snapshot is None:
            return [_ack(msg, msg.command, mav.MAV_RESULT_TEMPORARILY_REJECTED)]
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]  # the NED origin stays the home
    lat, lon, alt = _position(msg)
    if abs(lat) > 90 or abs(lon) > 180:
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]
    ap.home = GeoPoint(lat, lon, alt)
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _rtl(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    ap.set_mode(mode_for_role(ap.flavour, Role.RTL))
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED)]


def _pause_continue(ap: Autopilot, msg: mav.MAVLink_message, s: Scheduler) -> list[Reply]:
    role = Role.AUTO if _int(msg.param1) == 1 else Role.HOLD
    reason = ap.set_mode(mode_for_role(ap.flavour, role))
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED if reason is None else _refused(ap))]


def _set_current(ap: Autopilot, msg: mav.MAVLink_message, sch: Scheduler) -> list[Reply]:
    ok = ap.missions.set_current(_int(msg.param1))
    return [_ack(msg, msg.command, mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_DENIED)]


Handler = Callable[["Autopilot", mav.MAVLink_message, Scheduler], list[Reply]]
_HANDLERS: dict[int, Handler] = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM: _arm,
    mav.MAV_CMD_DO_SET_MODE: _do_set_mode,
    mav.MAV_CMD_MISSION_START: _mission_start,
    mav.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_message,
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: _set_interval,
    mav.MAV_CMD_GET_MESSAGE_INTERVAL: _get_interval,
    mav.MAV_CMD_DO_SET_SERVO: _set_servo,
    mav.MAV_CMD_DO_SET_ACTUATOR: _set_actuator,
    mav.MAV_CMD_DO_REPOSITION: _reposition,
    mav.MAV_CMD_DO_SET_HOME: _set_home,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,
    mav.MAV_CMD_DO_PAUSE_CONTINUE: _pause_continue,
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: _set_current,
}


def handle(ap: Autopilot, msg: mav.MAVLink_message, scheduler: Scheduler) -> list[Reply]:
    handler = _HANDLERS.get(msg.command)
    if handler is None:
        return [_ack(msg, msg.command, mav.MAV_RESULT_UNSUPPORTED)]
    try:
        return handler(ap, msg, scheduler)
    except (ValueError, OverflowError, KeyError) as exc:
        # A malformed parameter must not take the autopilot down: refuse the command.
        log.warning("command %d refused: %s", msg.command, exc)
        return [_ack(msg, msg.command, mav.MAV_RESULT_DENIED)]


FTP_NAK = 129  # MAVLink FTP opcode
FTP_ERR_UNKNOWN_COMMAND = 7


def ftp_nak(msg: mav.MAVLink_message) -> Reply:
    """MAVLink FTP is not served: every request gets NAK UnknownCommand, which makes a GCS
    (MAVProxy, QGC) fall back to the parameter protocol at once instead of timing out."""
    payload = bytes(msg.payload)
    seq = int.from_bytes(payload[0:2], "little")
    session, opcode = payload[2], payload[3]
    reply = bytearray(251)
    reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
    reply[2], reply[3], reply[4], reply[5] = session, FTP_NAK, 1, opcode
    reply[12] = FTP_ERR_UNKNOWN_COMMAND
    return Reply(
        mav.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)
        )
    )


def request_data_stream(sch: Scheduler, msg: mav.MAVLink_message) -> None:
    """REQUEST_DATA_STREAM (ArduPilot only; no reply): a rate for a group of streams."""
    groups = (
        DATA_STREAMS.keys()
        if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL
        else ([msg.req_stream_id] if msg.req_stream_id in DATA_STREAMS else [])
    )
    rate = float(msg.req_message_rate) if msg.start_stop else 0.0
    for group in groups:
        for name in DATA_STREAMS[group]:
            sch.set_rate(name, rate)
