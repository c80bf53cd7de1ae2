"""Telemetry from the autopilot, decoded from MAVLink into SI dataclasses.

This is the one module of the link that speaks wire units (degE7, mm, cm/s, cdeg, mV, cA):
each `decode_*` takes a pymavlink message and returns a frozen dataclass in SI units and the
project's frames (NED world, FRD body; `companion.frames`). `Telemetry` keeps the latest of each.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from companion.frames import Euler, GeoPoint
from companion.link.modes import DecodedMode, Flavour, decode_mode, flavour_from_autopilot
from companion.wire_units import deg_from_degE7, m_from_mm, mps_from_cmps, rad_from_cdeg

__all__ = [
    "AttitudeSample",
    "AutopilotStatus",
    "BatterySample",
    "GpsFix",
    "MissionCurrent",
    "PositionSample",
    "Telemetry",
    "TruthSample",
    "decode",
    "decoded_fields",
]

MAV_MODE_FLAG_SAFETY_ARMED = 128


@dataclass(frozen=True)
class AutopilotStatus:
    """From HEARTBEAT."""

    flavour: Flavour
    armed: bool
    mode: DecodedMode
    custom_mode: int
    system_status: int


@dataclass(frozen=True)
class PositionSample:
    """From GLOBAL_POSITION_INT."""

    t_s: float  # autopilot time since boot
    point: GeoPoint  # altitude above mean sea level
    relative_alt_m: float
    vel_ned_mps: tuple[float, float, float]
    heading_rad: float | None  # None when the autopilot does not know it


@dataclass(frozen=True)
class AttitudeSample:
    """From ATTITUDE: Z-Y-X Euler angles of FRD in NED, and body rates."""

    t_s: float
    euler: Euler
    omega_frd_radps: tuple[float, float, float]


@dataclass(frozen=True)
class GpsFix:
    """From GPS_RAW_INT."""

    fix_type: int
    satellites: int
    point: GeoPoint
    h_acc_m: float | None


@dataclass(frozen=True)
class BatterySample:
    """From SYS_STATUS."""

    voltage_v: float
    current_a: float | None
    remaining_pct: int | None


@dataclass(frozen=True)
class MissionCurrent:
    """From MISSION_CURRENT: the autopilot's current item and (MAVLink 2) the mission's size."""

    seq: int
    total: int | None


@dataclass(frozen=True)
class TruthSample:
    """From SIM_STATE (SITL only): the simulator's true state."""

    point: GeoPoint
    euler: Euler
    vel_ned_mps: tuple[float, float, float]
    omega_frd_radps: tuple[float, float, float]


def _heartbeat(msg: Any) -> AutopilotStatus:
    flavour = flavour_from_autopilot(msg.autopilot)
    return AutopilotStatus(
        flavour=flavour,
        armed=bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
        mode=decode_mode(flavour, msg.custom_mode),
        custom_mode=int(msg.custom_mode),
        system_status=int(msg.system_status),
    )


def _global_position(msg: Any) -> PositionSample:
    # hdg is centidegrees 0..35999, UINT16_MAX when unknown.
    heading = None if msg.hdg == 65535 else rad_from_cdeg(msg.hdg)
    return PositionSample(
        t_s=msg.time_boot_ms / 1000.0,
        point=GeoPoint(deg_from_degE7(msg.lat), deg_from_degE7(msg.lon), m_from_mm(msg.alt)),
        relative_alt_m=m_from_mm(msg.relative_alt),
        vel_ned_mps=(mps_from_cmps(msg.vx), mps_from_cmps(msg.vy), mps_from_cmps(msg.vz)),
        heading_rad=heading,
    )


def _attitude(msg: Any) -> AttitudeSample:
    return AttitudeSample(
        t_s=msg.time_boot_ms / 1000.0,
        euler=Euler(float(msg.roll), float(msg.pitch), float(msg.yaw)),
        omega_frd_radps=(float(msg.rollspeed), float(msg.pitchspeed), float(msg.yawspeed)),
    )


def _gps_raw(msg: Any) -> GpsFix:
    h_acc_mm = getattr(msg, "h_acc", 0)
    return GpsFix(
        fix_type=int(msg.fix_type),
        satellites=int(msg.satellites_visible),
        point=GeoPoint(deg_from_degE7(msg.lat), deg_from_degE7(msg.lon), m_from_mm(msg.alt)),
        h_acc_m=m_from_mm(h_acc_mm) if h_acc_mm else None,
    )


def _sys_status(msg: Any) -> BatterySample:
    # voltage_battery in mV (UINT16_MAX unknown), current_battery in cA (-1 unknown).
    return BatterySample(
        voltage_v=msg.voltage_battery / 1000.0 if msg.voltage_battery != 65535 else math.nan,
        current_a=msg.current_battery / 100.0 if msg.current_battery >= 0 else None,
        remaining_pct=int(msg.battery_remaining) if msg.battery_remaining >= 0 else None,
    )


def _mission_current(msg: Any) -> MissionCurrent:
    total = getattr(msg, "total", 0)
    # total is UINT16_MAX when the autopilot does not fill the extension.
    return MissionCurrent(int(msg.seq), int(total) if total not in (0, 65535) else None)


def _sim_state(msg: Any) -> TruthSample:
    lat = deg_from_degE7(msg.lat_int) if getattr(msg, "lat_int", 0) else float(msg.lat)
    lon = deg_from_degE7(msg.lon_int) if getattr(msg, "lon_int", 0) else float(msg.lon)
    return TruthSample(
        point=GeoPoint(lat, lon, float(msg.alt)),
        euler=Euler(float(msg.roll), float(msg.pitch), float(msg.yaw)),
        vel_ned_mps=(float(msg.vn), float(msg.ve), float(msg.vd)),
        omega_frd_radps=(float(msg.xgyro), float(msg.ygyro), float(msg.zgyro)),
    )


def _home(msg: Any) -> GeoPoint:
    return GeoPoint(
        deg_from_degE7(msg.latitude), deg_from_degE7(msg.longitude), m_from_mm(msg.altitude)
    )


_DECODERS = {
    "HEARTBEAT": ("status", _heartbeat),
    "GLOBAL_POSITION_INT": ("position", _global_position),
    "ATTITUDE": ("attitude", _attitude),
    "GPS_RAW_INT": ("gps", _gps_raw),
    "SYS_STATUS": ("battery", _sys_status),
    "MISSION_CURRENT": ("mission_current", _mission_current),
    "SIM_STATE": ("truth", _sim_state),
    "HOME_POSITION": ("home", _home),
}


@dataclass(frozen=True)
class Telemetry:
    """The latest decoded value of each kind, and when (companion clock) it arrived."""

    status: AutopilotStatus | None = None
    position: PositionSample | None = None
    attitude: AttitudeSample | None = None
    gps: GpsFix | None = None
    battery: BatterySample | None = None
    mission_current: MissionCurrent | None = None
    truth: TruthSample | None = None
    home: GeoPoint | None = None
    heartbeat_t_s: float | None = None


def decode(telemetry: Telemetry, msg: Any, now_s: float) -> Telemetry:
    """`telemetry` updated with `msg` (from the autopilot); unchanged for other messages."""
    changes = decoded_fields(msg, now_s)
    return dataclasses.replace(telemetry, **changes) if changes else telemetry


def decoded_fields(msg: Any, now_s: float) -> dict[str, Any] | None:
    """The `Telemetry` fields `msg` sets (None for a message it does not keep): a batch of
    messages is folded into one `dataclasses.replace`, later ones winning, as `decode` one
    at a time would leave it."""
    entry = _DECODERS.get(msg.get_type())
    if entry is None:
        return None
    field, decoder = entry
    if field == "status":
        return {field: decoder(msg), "heartbeat_t_s": now_s}
    return {field: decoder(msg)}
