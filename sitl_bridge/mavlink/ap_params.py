"""The emulated autopilot's own parameters and the MAVLink parameter protocol server.

These are firmware parameters (names, types, defaults and ranges as ArduPilot Rover and PX4
document them), not the companion's: the companion's tuning lives in `params/` and the
companion serves it itself on component 191. Only parameters the bridge acts on are listed.

Encoding of integer parameters in PARAM_VALUE/PARAM_SET's float field: ArduPilot casts
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST), PX4 copies the bytes
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); both are announced in AUTOPILOT_VERSION.
A PARAM_SET is always answered with PARAM_VALUE carrying the value now held, so a refused set
(unknown name, out of range, not a whole number) shows as the old value, with a STATUSTEXT
saying why (ArduPilot itself stays silent on unknown names).
"""

from __future__ import annotations

import logging
import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from sitl_bridge.mavlink import servo_outputs as so
from sitl_bridge.mavlink.mission import Reply
from sitl_bridge.mavlink.modes import Flavour

__all__ = ["ParamServer", "ParamSpec", "param_table"]

log = logging.getLogger(__name__)

_INT8 = mav.MAV_PARAM_TYPE_INT8
_INT16 = mav.MAV_PARAM_TYPE_INT16
_INT32 = mav.MAV_PARAM_TYPE_INT32
_REAL32 = mav.MAV_PARAM_TYPE_REAL32
_INT_TYPES = frozenset(
    {
        _INT8,
        _INT16,
        _INT32,
        mav.MAV_PARAM_TYPE_UINT8,
        mav.MAV_PARAM_TYPE_UINT16,
        mav.MAV_PARAM_TYPE_UINT32,
    }
)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    param_type: int  # MAV_PARAM_TYPE
    default: float
    lo: float
    hi: float
    doc: str


# ArduPilot Rover 4.5 (Rover/Parameters.cpp, SRV_Channel, RC_Channels): the failsafe and the
# outputs' functions (skid-steer: SERVO1 = ThrottleLeft 73, SERVO3 = ThrottleRight 74; the
# bridge's `outputs` section may boot others, as a parameter file loaded on the Cube would).
_ARDUPILOT = (
    ParamSpec("SYSID_THISMAV", _INT16, 1, 1, 255, "MAVLink system id"),
    ParamSpec("SYSID_MYGCS", _INT16, 255, 1, 255, "GCS system id: failsafe, RC_CHANNELS_OVERRIDE"),
    ParamSpec("FS_ACTION", _INT8, 2, 0, 6, "failsafe action: 0 none, 1 RTL, 2 Hold, ..."),
    ParamSpec("FS_TIMEOUT", _REAL32, 1.5, 1.0, 100.0, "failsafe timeout, s"),
    ParamSpec("FS_GCS_ENABLE", _INT8, 0, 0, 2, "GCS heartbeat loss failsafe: 0 off, 1 on"),
    ParamSpec("ARMING_CHECK", _INT32, 1, 0, 2**24, "pre-arm checks: 0 none, 1 all"),
    ParamSpec("ARMING_REQUIRE", _INT8, 1, 0, 2, "arming required before driving"),
    ParamSpec("WP_RADIUS", _REAL32, 2.0, 0.0, 100.0, "waypoint radius, m"),
    ParamSpec("WP_SPEED", _REAL32, 2.0, 0.0, 100.0, "waypoint speed, m/s"),
    ParamSpec("WP_PIVOT_ANGLE", _INT16, 60, 0, 360, "pivot turn angle, deg"),
    ParamSpec("WP_PIVOT_RATE", _INT16, 60, 0, 360, "pivot turn rate, deg/s"),
    ParamSpec(
        "RC_OVERRIDE_TIME", _REAL32, 3.0, -1.0, 120.0, "RC override timeout, s (-1 none, 0 off)"
    ),
    *(
        ParamSpec(
            f"SERVO{n}_FUNCTION",
            _INT16,
            {1: so.THROTTLE_LEFT, 3: so.THROTTLE_RIGHT}.get(n, so.FUNCTION_NONE),
            -1,
            200,
            f"output {n} function: 0 none, 50 + n RCINn, 73 ThrottleLeft, 74 ThrottleRight",
        )
        for n in range(1, so.OUTPUTS + 1)
    ),
    ParamSpec("SERVO1_MIN", _INT16, 1000, 500, 2200, "output 1 minimum PWM, us"),
    ParamSpec("SERVO1_TRIM", _INT16, 1500, 500, 2200, "output 1 trim PWM, us"),
    ParamSpec("SERVO1_MAX", _INT16, 2000, 500, 2200, "output 1 maximum PWM, us"),
    ParamSpec("SERVO3_MIN", _INT16, 1000, 500, 2200, "output 3 minimum PWM, us"),
    ParamSpec("SERVO3_TRIM", _INT16, 1500, 500, 2200, "output 3 trim PWM, us"),
    ParamSpec("SERVO3_MAX", _INT16, 2000, 500, 2200, "output 3 maximum PWM, us"),
)

# PX4 1.15 (commander, navigator, mavlink modules).
_PX4 = (
    ParamSpec("MAV_SYS_ID", _INT32, 1, 1, 250, "MAVLink system id"),
    ParamSpec("MAV_TYPE", _INT32, 10, 0, 40, "vehicle type (10 ground rover)"),
    ParamSpec("COM_DL_LOSS_T", _INT32, 10, 5, 300, "GCS data link loss timeout, s"),
    ParamSpec("NAV_DLL_ACT", _INT32, 0, 0, 6, "data link loss action: 0 off, 1 hold, 2 RTL"),
    ParamSpec("COM_ARM_WO_GPS", _INT32, 1, 0, 2, "arming without GPS: 0 deny, 1 allow"),
    ParamSpec("COM_RC_IN_MODE", _INT32, 3, 0, 4, "manual control input"),
    ParamSpec("NAV_ACC_RAD", _REAL32, 2.0, 0.05, 200.0, "acceptance radius, m"),
    ParamSpec("RD_MAX_SPEED", _REAL32, 2.0, 0.0, 100.0, "maximum speed, m/s"),
)


def param_table(flavour: Flavour) -> tuple[ParamSpec, ...]:
    return _ARDUPILOT if flavour is Flavour.ARDUPILOT else _PX4


def _encode(value: float, param_type: int, bytewise: bool) -> float:
    if bytewise and param_type in _INT_TYPES:
        return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
    return float(value)


def _decode(raw: float, param_type: int, bytewise: bool) -> float:
    if bytewise and param_type in _INT_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return raw


class ParamServer:
    """Holds the autopilot's parameters and answers PARAM_REQUEST_LIST/READ and PARAM_SET."""

    def __init__(self, flavour: Flavour, overrides: Mapping[str, float] | None = None) -> None:
        self._specs = param_table(flavour)
        self._bytewise = flavour is Flavour.PX4
        self._values = {s.name: float(s.default) for s in self._specs}
        self._index = {s.name: i for i, s in enumerate(self._specs)}
        for name, value in (overrides or {}).items():
            reason = self._refusal(name, value)
            if reason is not None:
                raise ValueError(f"autopilot parameter {name} = {value}: {reason}")
            self._values[name] = float(value)

    def get(self, name: str) -> float:
        return self._values[name]

    def handle(self, msg: mav.MAVLink_message) -> list[Reply]:
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            return [self._value(i) for i in range(len(self._specs))]
        if kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                if msg.param_index >= len(self._specs):
                    return [self._text(f"Param index {msg.param_index} out of range")]
                return [self._value(msg.param_index)]
            index = self._index.get(msg.param_id)
            if index is None:
                return [self._text(f"Unknown parameter {msg.param_id}")]
            return [self._value(index)]
        if kind == "PARAM_SET":
            return self._set(msg)
        raise ValueError(f"not a parameter protocol message: {kind}")

    def _set(self, msg: mav.MAVLink_message) -> list[Reply]:
        name = msg.param_id
        index = self._index.get(name)
        if index is None:
            log.warning("PARAM_SET of unknown parameter %r", name)
            return [self._text(f"Unknown parameter {name}")]
        spec = self._specs[index]
        value = _decode(msg.param_value, spec.param_type, self._bytewise)
        reason = self._refusal(name, value)
        if reason is not None:
            log.warning("PARAM_SET %s = %r refused: %s", name, value, reason)
            return [self._text(f"{name} not set: {reason}"), self._value(index)]
        self._values[name] = float(value)
        log.info("parameter %s set to %g", name, value)
        return [self._value(index)]

    def _refusal(self, name: str, value: float) -> str | None:
        index = self._index.get(name)
        if index is None:
            return "no such parameter"
        spec = self._specs[index]
        if not math.isfinite(value):
            return "not a finite number"
        if spec.param_type in _INT_TYPES and not float(value).is_integer():
            return "not a whole number"
        if not spec.lo <= value <= spec.hi:
            return f"outside [{spec.lo:g}, {spec.hi:g}]"
        return None

    def _value(self, index: int) -> Reply:
        spec = self._specs[index]
        raw = _encode(self._values[spec.name], spec.param_type, self._bytewise)
        return Reply(
            mav.MAVLink_param_value_message(
                spec.name.encode(), raw, spec.param_type, len(self._specs), index
            )
        )

    @staticmethod
    def _text(text: str) -> Reply:
        return Reply(mav.MAVLink_statustext_message(mav.MAV_SEVERITY_WARNING, text.encode(), 0, 0))
