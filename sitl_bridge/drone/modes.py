"""Flight modes of the two multicopter autopilots the drone impersonates, as HEARTBEAT encodes them.

ArduCopter puts the mode number in `custom_mode` (ArduCopter/mode.h: STABILIZE 0, ACRO 1,
ALT_HOLD 2, AUTO 3, GUIDED 4, LOITER 5, RTL 6, CIRCLE 7, LAND 9, POSHOLD 16, BRAKE 17,
SMART_RTL 21); PX4 packs `main << 16 | sub << 24` (px4_custom_mode.h) as for the rover
(`sitl_bridge.mavlink.modes`), with the multicopter's AUTO.TAKEOFF (4/2) and AUTO.LAND (4/6).
Each mode has a role: what the simulated vehicle does in it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from sitl_bridge.mavlink.modes import Flavour, find_by_custom, find_by_name
from sitl_bridge.mavlink.modes import px4_custom_mode as _px4

__all__ = [
    "CopterMode",
    "CopterRole",
    "copter_mode_by_custom",
    "copter_mode_by_name",
    "copter_mode_for_role",
    "copter_modes",
]


class CopterRole(enum.Enum):
    HOLD = "hold"  # stop and hover where it is (on the ground: stay)
    GUIDED = "guided"  # fly to / at the target a GCS or companion sets
    TAKEOFF = "takeoff"  # climb to the takeoff altitude, then hold
    LAND = "land"  # descend at the landing speed, disarm on the ground
    RTL = "rtl"  # climb to the return altitude, fly home, land
    OTHER = "other"  # pilot modes: without RC the simulated vehicle holds


@dataclass(frozen=True)
class CopterMode:
    name: str
    custom_mode: int
    role: CopterRole
    base_flags: int


_CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
_MANUAL = _CUSTOM | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
_NAV = (
    _CUSTOM
    | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    | mav.MAV_MODE_FLAG_GUIDED_ENABLED
    | mav.MAV_MODE_FLAG_AUTO_ENABLED
)
# ArduCopter (GCS_Mavlink.cpp base_mode()): STABILIZE and MANUAL_INPUT in every mode, GUIDED in
# those that navigate by themselves, never AUTO_ENABLED.
_AC = _MANUAL
_AC_NAV = _MANUAL | mav.MAV_MODE_FLAG_GUIDED_ENABLED

_ARDUCOPTER: tuple[CopterMode, ...] = (
    CopterMode("STABILIZE", 0, CopterRole.OTHER, _AC),
    CopterMode("ACRO", 1, CopterRole.OTHER, _AC),
    CopterMode("ALT_HOLD", 2, CopterRole.OTHER, _AC),
    CopterMode("AUTO", 3, CopterRole.HOLD, _AC_NAV),  # no mission flown: hold
    CopterMode("GUIDED", 4, CopterRole.GUIDED, _AC_NAV),
    CopterMode("LOITER", 5, CopterRole.HOLD, _AC_NAV),
    CopterMode("RTL", 6, CopterRole.RTL, _AC_NAV),
    CopterMode("CIRCLE", 7, CopterRole.HOLD, _AC_NAV),
    CopterMode("LAND", 9, CopterRole.LAND, _AC),
    CopterMode("POSHOLD", 16, CopterRole.HOLD, _AC_NAV),
    CopterMode("BRAKE", 17, CopterRole.HOLD, _AC_NAV),
    CopterMode("SMART_RTL", 21, CopterRole.RTL, _AC_NAV),
)


_PX4: tuple[CopterMode, ...] = (
    CopterMode("MANUAL", _px4(1), CopterRole.OTHER, _MANUAL),
    CopterMode("ALTCTL", _px4(2), CopterRole.OTHER, _MANUAL),
    CopterMode("POSCTL", _px4(3), CopterRole.HOLD, _MANUAL),
    CopterMode("AUTO.READY", _px4(4, 1), CopterRole.HOLD, _NAV),
    CopterMode("AUTO.TAKEOFF", _px4(4, 2), CopterRole.TAKEOFF, _NAV),
    CopterMode("AUTO.LOITER", _px4(4, 3), CopterRole.HOLD, _NAV),
    CopterMode("AUTO.MISSION", _px4(4, 4), CopterRole.HOLD, _NAV),  # no mission flown
    CopterMode("AUTO.RTL", _px4(4, 5), CopterRole.RTL, _NAV),
    CopterMode("AUTO.LAND", _px4(4, 6), CopterRole.LAND, _NAV),
    CopterMode("ACRO", _px4(5), CopterRole.OTHER, _MANUAL),
    CopterMode("OFFBOARD", _px4(6), CopterRole.GUIDED, _NAV),
    CopterMode("STABILIZED", _px4(7), CopterRole.OTHER, _MANUAL),
)

_TABLES = {Flavour.ARDUPILOT: _ARDUCOPTER, Flavour.PX4: _PX4}

# ArduCopter takes off inside GUIDED (NAV_TAKEOFF does not change mode); PX4 has its own mode.
_FOR_ROLE = {
    Flavour.ARDUPILOT: {
        CopterRole.HOLD: "LOITER",
        CopterRole.GUIDED: "GUIDED",
        CopterRole.TAKEOFF: "GUIDED",
        CopterRole.LAND: "LAND",
        CopterRole.RTL: "RTL",
    },
    Flavour.PX4: {
        CopterRole.HOLD: "AUTO.LOITER",
        CopterRole.GUIDED: "OFFBOARD",
        CopterRole.TAKEOFF: "AUTO.TAKEOFF",
        CopterRole.LAND: "AUTO.LAND",
        CopterRole.RTL: "AUTO.RTL",
    },
}


def copter_modes(flavour: Flavour) -> tuple[CopterMode, ...]:
    return _TABLES[flavour]


def copter_mode_by_name(flavour: Flavour, name: str) -> CopterMode:
    return find_by_name(_TABLES[flavour], name, f"{flavour.value} copter")


def copter_mode_by_custom(flavour: Flavour, custom_mode: int) -> CopterMode:
    """The mode a custom_mode selects; PX4's AUTO without sub-mode reads as AUTO.LOITER."""
    return find_by_custom(_TABLES[flavour], flavour, custom_mode, f"{flavour.value} copter")


def copter_mode_for_role(flavour: Flavour, role: CopterRole) -> CopterMode:
    return copter_mode_by_name(flavour, _FOR_ROLE[flavour][role])
