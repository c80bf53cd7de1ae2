"""Mode following: what the autopilot's arming state and mode ask of the companion (pure).

disarmed → IDLE (wheel motors at zero); MANUAL-type modes → IDLE (a person drives through the
autopilot); HOLD → HOLD; AUTO → MISSION; GUIDED → GUIDED to the GCS's target (HOLD until one
is set); RTL → RTL (drive home, then hold). PX4 answers DO_REPOSITION with AUTO.LOITER about the
new point, so a loiter with a target set after it began is GUIDED there.

After an autopilot link loss while armed (the failsafe: wheels at zero), the rover stays
STOPPED when the link returns (wheels at zero, legs holding) until the autopilot reports
another mode or a disarm, as ArduPilot Rover stays in HOLD after its failsafe; with
`failsafe.resume_on_recovery` the mode in force carries on at once (`recovery_step`). The
navigation failsafe (`position_hold_step`: the estimate's uncertainty above its bound) follows
the same rules when the position is fit again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

from companion.frames import GeoPoint, ned_from_geodetic
from companion.link.modes import Flavour, Mode
from companion.wire_units import deg_from_degE7

__all__ = [
    "Activity",
    "GuidedTarget",
    "PositionHold",
    "Recovery",
    "choose_activity",
    "position_hold_step",
    "recovery_step",
    "target_from_message",
]

MAV_CMD_DO_REPOSITION = 192
# POSITION_TARGET_GLOBAL_INT type_mask: bits 0-2 set = position ignored.
POSITION_IGNORED = 0b111


class Activity(Enum):
    IDLE = "idle"
    HOLD = "hold"
    MISSION = "mission"
    GUIDED = "guided"
    RTL = "rtl"
    STOPPED = "stopped"  # link back after a failsafe: wheels at zero until a mode is set
    DRIVE_FAULT = "drive fault"  # companion.runtime.drive_fault: every motor at zero


@dataclass(frozen=True)
class GuidedTarget:
    north_m: float
    east_m: float
    set_t_s: float  # when it was set (companion clock)
    speed_mps: float | None = None  # None: the mission's cruise speed
    # False: a moving aim point driven through, never stopped at (the cooperation's follow).
    stop_at_target: bool = True


def choose_activity(
    connected: bool,
    armed: bool,
    mode: Mode,
    flavour: Flavour,
    mode_since_s: float,
    target: GuidedTarget | None,
) -> Activity:
    if not connected or not armed:
        return Activity.IDLE
    if mode is Mode.AUTO:
        return Activity.MISSION
    if mode is Mode.RTL:
        return Activity.RTL
    if mode is Mode.GUIDED:
        return Activity.GUIDED if target is not None else Activity.HOLD
    if mode is Mode.HOLD:
        if flavour is Flavour.PX4 and target is not None and target.set_t_s >= mode_since_s:
            return Activity.GUIDED
        return Activity.HOLD
    return Activity.IDLE


@dataclass(frozen=True)
class Recovery:
    """Failsafe recovery state: was the link lost while armed, and the mode stopped in."""

    lost_armed: bool = False
    stopped_in: Mode | None = None  # stopped until the mode differs from this one


def recovery_step(
    state: Recovery, connected: bool, armed: bool, mode: Mode, resume: bool
) -> tuple[Recovery, str | None]:
    """The next recovery state, and the STATUSTEXT to say when it changes (else None)."""
    if not connected:
        return Recovery(state.lost_armed or armed, None), None
    if state.lost_armed:
        if resume or not armed:
            return Recovery(), f"companion: autopilot link back, resuming {mode.name}"
        return (
            Recovery(False, mode),
            f"companion: autopilot link back, stopped until a mode is set ({mode.name} now)",
        )
    if state.stopped_in is not None and (not armed or mode is not state.stopped_in):
        return Recovery(), f"companion: mode {mode.name} set, failsafe stop cleared"
    return state, None


@dataclass(frozen=True)
class PositionHold:
    """The navigation failsafe (ArduPilot Rover's EKF failsafe, FS_EKF_ACTION = hold): the
    position is unfit to drive on (its uncertainty above the bound), or was and is fit again
    but the rover waits for a mode, as after the link failsafe (`recovery_step`)."""

    holding: bool = False
    stopped_in: Mode | None = None  # fit again: stopped until the mode differs from this one

    @property
    def stopped(self) -> bool:
        return self.holding or self.stopped_in is not None


def position_hold_step(
    state: PositionHold, position_ok: bool, reason: str, armed: bool, mode: Mode, resume: bool
) -> tuple[PositionHold, str | None]:
    """The next navigation-failsafe state, and the STATUSTEXT to say when it changes (else
    None). `reason` says why the position is unfit; `resume` is `failsafe.resume_on_recovery`."""
    if not position_ok:
        if state.holding:
            return state, None
        return PositionHold(True), f"companion: holding, {reason}"
    if state.holding:
        if resume or not armed:
            return PositionHold(), f"companion: position fit again, resuming {mode.name}"
        return (
            PositionHold(False, mode),
            f"companion: position fit again, stopped until a mode is set ({mode.name} now)",
        )
    if state.stopped_in is not None and (not armed or mode is not state.stopped_in):
        return PositionHold(), f"companion: mode {mode.name} set, position hold cleared"
    return state, None


def target_from_message(msg: Any, reference: GeoPoint) -> tuple[float, float] | None:
    """North, east (m about `reference`) of a GUIDED target a message carries, else None.

    The autopilot streams its target as POSITION_TARGET_GLOBAL_INT (ArduPilot in GUIDED, PX4
    in a reposition); a GCS may also address DO_REPOSITION or SET_POSITION_TARGET_GLOBAL_INT
    to the companion directly. lat/lon 0,0 and non-finite values carry no target.
    """
    kind = msg.get_type()
    lat = lon = None
    if kind in ("POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_GLOBAL_INT"):
        if msg.type_mask & POSITION_IGNORED != POSITION_IGNORED:
            lat, lon = deg_from_degE7(msg.lat_int), deg_from_degE7(msg.lon_int)
    elif kind == "COMMAND_INT" and msg.command == MAV_CMD_DO_REPOSITION:
        lat, lon = deg_from_degE7(msg.x), deg_from_degE7(msg.y)
    elif kind == "COMMAND_LONG" and msg.command == MAV_CMD_DO_REPOSITION:
        lat, lon = float(msg.param5), float(msg.param6)
    if lat is None or lon is None or not (math.isfinite(lat) and math.isfinite(lon)):
        return None
    if lat == 0.0 and lon == 0.0:
        return None
    n, e, _ = ned_from_geodetic(GeoPoint(lat, lon, reference.alt_m), reference)
    return (n, e)
