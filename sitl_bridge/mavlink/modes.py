"""Flight modes of the two autopilots the bridge impersonates, as their HEARTBEATs encode them.

ArduPilot Rover puts its mode number straight into `custom_mode` (Rover/mode.h: MANUAL 0 …
GUIDED 15). PX4 packs `main_mode << 16 | sub_mode << 24` (px4_custom_mode.h) and sets
base_mode flags per main mode. Names are those the clients print: pymavlink's
`mode_mapping_bynumber(MAV_TYPE_GROUND_ROVER)` for ArduPilot, PX4's own `MAIN.SUB` names for PX4
(pymavlink shows the sub-mode alone, e.g. MISSION, LOITER; MAVSDK shows Mission, Hold).

Each mode has a *role*, the only thing the rest of the bridge needs: what the rover is asked to do.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

from pymavlink.dialects.v20 import common as mav

__all__ = [
    "Flavour",
    "Mode",
    "ModeError",
    "Role",
    "TableMode",
    "base_mode_flags",
    "find_by_custom",
    "find_by_name",
    "mode_by_custom",
    "mode_by_name",
    "mode_for_role",
    "modes",
    "px4_custom_mode",
]


class ModeError(ValueError):
    """A mode name or number the selected autopilot does not have."""


class Flavour(enum.Enum):
    ARDUPILOT = "ardupilot"
    PX4 = "px4"

    @property
    def mav_autopilot(self) -> int:
        if self is Flavour.ARDUPILOT:
            return mav.MAV_AUTOPILOT_ARDUPILOTMEGA
        return mav.MAV_AUTOPILOT_PX4


class Role(enum.Enum):
    MANUAL = "manual"  # outputs from RC (or RC override)
    HOLD = "hold"  # stop and stay
    AUTO = "auto"  # execute the stored mission (the companion drives it)
    GUIDED = "guided"  # go to a position target (DO_REPOSITION)
    RTL = "rtl"  # return to home
    OFFBOARD = "offboard"  # an external computer commands the vehicle
    OTHER = "other"  # a mode the rover never uses but the firmware has
    INITIALISING = "initialising"


@dataclass(frozen=True)
class Mode:
    name: str
    custom_mode: int
    role: Role
    base_flags: int  # base_mode bits this mode sets (without SAFETY_ARMED)


_CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
_MANUAL_INPUT = mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
_STABILIZE = mav.MAV_MODE_FLAG_STABILIZE_ENABLED
_GUIDED = mav.MAV_MODE_FLAG_GUIDED_ENABLED
_AUTO = mav.MAV_MODE_FLAG_AUTO_ENABLED

# ArduPilot Rover (Rover/mode.h). ArduPilot sets GUIDED_ENABLED in the modes that navigate by
# themselves and STABILIZE_ENABLED in all but MANUAL (GCS_Mavlink.cpp base_mode()).
_AP_NAV = _CUSTOM | _STABILIZE | _GUIDED | _AUTO
_ARDUPILOT: tuple[Mode, ...] = (
    Mode("MANUAL", 0, Role.MANUAL, _CUSTOM | _MANUAL_INPUT),
    Mode("ACRO", 1, Role.OTHER, _CUSTOM | _MANUAL_INPUT | _STABILIZE),
    Mode("STEERING", 3, Role.OTHER, _CUSTOM | _MANUAL_INPUT | _STABILIZE),
    Mode("HOLD", 4, Role.HOLD, _CUSTOM | _STABILIZE),
    Mode("LOITER", 5, Role.HOLD, _AP_NAV),
    Mode("FOLLOW", 6, Role.OTHER, _AP_NAV),
    Mode("SIMPLE", 7, Role.OTHER, _CUSTOM | _MANUAL_INPUT | _STABILIZE),
    Mode("DOCK", 8, Role.OTHER, _AP_NAV),
    Mode("CIRCLE", 9, Role.OTHER, _AP_NAV),
    Mode("AUTO", 10, Role.AUTO, _AP_NAV),
    Mode("RTL", 11, Role.RTL, _AP_NAV),
    Mode("SMART_RTL", 12, Role.RTL, _AP_NAV),
    Mode("GUIDED", 15, Role.GUIDED, _AP_NAV),
    Mode("INITIALISING", 16, Role.INITIALISING, _CUSTOM),
)


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode word: main mode in byte 2, sub-mode in byte 3 (px4_custom_mode.h)."""
    return (main << 16) | (sub << 24)


_px4 = px4_custom_mode


# PX4 (px4_custom_mode.h); base flags as PX4's commander reports them (pymavlink's px4_map).
_PX4_MANUAL_FLAGS = _CUSTOM | _MANUAL_INPUT | _STABILIZE
_PX4_AUTO_FLAGS = _CUSTOM | _STABILIZE | _GUIDED | _AUTO
_PX4: tuple[Mode, ...] = (
    Mode("MANUAL", _px4(1), Role.MANUAL, _PX4_MANUAL_FLAGS),
    Mode("ALTCTL", _px4(2), Role.OTHER, _PX4_MANUAL_FLAGS),
    Mode("POSCTL", _px4(3), Role.OTHER, _PX4_MANUAL_FLAGS),
    Mode("AUTO.READY", _px4(4, 1), Role.HOLD, _PX4_AUTO_FLAGS),
    Mode("AUTO.LOITER", _px4(4, 3), Role.HOLD, _PX4_AUTO_FLAGS),
    Mode("AUTO.MISSION", _px4(4, 4), Role.AUTO, _PX4_AUTO_FLAGS),
    Mode("AUTO.RTL", _px4(4, 5), Role.RTL, _PX4_AUTO_FLAGS),
    Mode("ACRO", _px4(5), Role.OTHER, _CUSTOM | _MANUAL_INPUT),
    Mode("OFFBOARD", _px4(6), Role.OFFBOARD, _CUSTOM | _GUIDED | _AUTO | _STABILIZE),
    Mode("STABILIZED", _px4(7), Role.OTHER, _PX4_MANUAL_FLAGS),
)

_TABLES = {Flavour.ARDUPILOT: _ARDUPILOT, Flavour.PX4: _PX4}

# The mode the firmware falls into for each role the bridge asks for (failsafe HOLD, GUIDED
# reposition; PX4 has no GUIDED: DO_REPOSITION puts it in AUTO.LOITER at the new point).
_FOR_ROLE = {
    Flavour.ARDUPILOT: {
        Role.HOLD: "HOLD",
        Role.AUTO: "AUTO",
        Role.GUIDED: "GUIDED",
        Role.RTL: "RTL",
        Role.MANUAL: "MANUAL",
    },
    Flavour.PX4: {
        Role.HOLD: "AUTO.LOITER",
        Role.AUTO: "AUTO.MISSION",
        Role.GUIDED: "AUTO.LOITER",
        Role.RTL: "AUTO.RTL",
        Role.MANUAL: "MANUAL",
    },
}


def modes(flavour: Flavour) -> tuple[Mode, ...]:
    return _TABLES[flavour]


class TableMode(Protocol):
    """A row of a mode table (the rover's `Mode`, the drone's `CopterMode`)."""

    @property
    def name(self) -> str: ...

    @property
    def custom_mode(self) -> int: ...


M = TypeVar("M", bound=TableMode)


def find_by_name(table: Sequence[M], name: str, owner: str) -> M:
    """The row named `name` (any case); `owner` names the vehicle in the error."""
    wanted = name.upper()
    for mode in table:
        if mode.name == wanted:
            return mode
    raise ModeError(f"{owner} has no mode {name!r}")


def find_by_custom(table: Sequence[M], flavour: Flavour, custom_mode: int, owner: str) -> M:
    """The row a SET_MODE/DO_SET_MODE custom_mode selects.

    PX4 clients send main mode AUTO without a sub-mode (or sub 0) to mean "keep the current
    auto sub-mode"; it reads as AUTO.LOITER, as commander does when no mission runs.
    """
    if flavour is Flavour.PX4 and custom_mode == _px4(4):
        custom_mode = _px4(4, 3)
    for mode in table:
        if mode.custom_mode == custom_mode:
            return mode
    raise ModeError(f"{owner} has no custom_mode {custom_mode} (0x{custom_mode:08x})")


def mode_by_name(flavour: Flavour, name: str) -> Mode:
    return find_by_name(_TABLES[flavour], name, flavour.value)


def mode_by_custom(flavour: Flavour, custom_mode: int) -> Mode:
    return find_by_custom(_TABLES[flavour], flavour, custom_mode, flavour.value)


def mode_for_role(flavour: Flavour, role: Role) -> Mode:
    return mode_by_name(flavour, _FOR_ROLE[flavour][role])


def base_mode_flags(mode: Mode, armed: bool) -> int:
    return mode.base_flags | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
