"""The manoeuvre state machine (SPEC §6, thesis §4.1): ROTATE, MOVE, APPROACH, STOP.

Transitions, each with hysteresis so the rover does not chatter at a boundary:

    (start / new leg) -> STOP if final and within stop_radius, else APPROACH (frozen) if final
                         and within steer_freeze_radius, else ROTATE if |η| ≥ rotate_exit,
                         else APPROACH if final and within approach_radius, else MOVE
    ROTATE   -> MOVE or APPROACH  when |η| < rotate_exit                     (ALIGNED)
    MOVE     -> APPROACH          when final and within approach_radius      (NEAR_FINAL)
    APPROACH -> MOVE              when not final or beyond approach_exit     (LEFT_APPROACH)
    MOVE, APPROACH -> ROTATE      when |η| > rotate_enter (> rotate_exit)    (HEADING_ERROR)
    any unfrozen -> STOP          when final and within stop_radius          (ARRIVED)
    STOP     -> as at the start   when pushed beyond stop_exit_radius        (PUSHED_AWAY)

The final approach freezes its steering within steer_freeze_radius of the final point, as
ArduPilot's Rover stops steering by the bearing to a destination it has reached (WP_RADIUS or
past the finish line): close to the point any sideways offset of a few centimetres (estimate
noise, the last of the tracking error) makes |η| large, and steering at it saturates the yaw
rate or pivots on the spot. Frozen, the rover holds its heading and brakes on the distance to
the point along it, so it stops abeam of the point, where it passes closest; no pivot is
entered, and

    APPROACH (frozen) -> STOP     when the point is abeam (along the heading ≤ stop_radius) and
                                  the rover is at rest (below stopped_speed)  (ARRIVED)
    APPROACH (frozen) -> MOVE     as unfrozen: not final, or beyond approach_exit_radius
    MOVE -> APPROACH (frozen)     within steer_freeze_radius in one step (an estimate jump)

The turn direction of ROTATE is fixed when it is entered (the short way round, the sign of η)
so that noise at |η| ≈ 180° cannot reverse it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

from companion.guidance.params import ManoeuvreParams

__all__ = ["Manoeuvre", "ManoeuvreState", "Reason", "next_manoeuvre"]


class Manoeuvre(Enum):
    ROTATE = "rotate"
    MOVE = "move"
    APPROACH = "approach"
    STOP = "stop"


class Reason(Enum):
    START = "start"
    NEW_LEG = "new leg"
    ALIGNED = "heading error below rotate_exit"
    HEADING_ERROR = "heading error above rotate_enter"
    NEAR_FINAL = "within approach_radius of the final point"
    LEFT_APPROACH = "beyond approach_exit_radius or no longer the final point"
    ARRIVED = "at rest on the final point (within stop_radius, or abeam of it frozen)"
    PUSHED_AWAY = "beyond stop_exit_radius after stopping"


@dataclass(frozen=True)
class ManoeuvreState:
    manoeuvre: Manoeuvre | None = None  # None before the first update
    reason: Reason = Reason.START  # of the last transition
    rotate_sign: float = 1.0  # +1 clockwise, -1 counter-clockwise
    transitions: int = 0
    steer_frozen: bool = False  # APPROACH within steer_freeze_radius: heading held, no pivot


def _fresh(eta_rad: float, d_end_m: float, is_final: bool, p: ManoeuvreParams) -> Manoeuvre:
    if is_final and d_end_m < p.stop_radius_m:
        return Manoeuvre.STOP
    if is_final and d_end_m < p.steer_freeze_radius_m:
        return Manoeuvre.APPROACH  # frozen: on top of the point there is no heading to turn to
    if abs(eta_rad) >= p.rotate_exit_rad:
        return Manoeuvre.ROTATE
    if is_final and d_end_m < p.approach_radius_m:
        return Manoeuvre.APPROACH
    return Manoeuvre.MOVE


def _driving(d_end_m: float, is_final: bool, p: ManoeuvreParams) -> Manoeuvre:
    return Manoeuvre.APPROACH if is_final and d_end_m < p.approach_radius_m else Manoeuvre.MOVE


def next_manoeuvre(
    state: ManoeuvreState,
    eta_rad: float,
    distance_to_end_m: float,
    is_final: bool,
    new_leg: bool,
    p: ManoeuvreParams,
    along_heading_m: float | None = None,
    ground_speed_mps: float = 0.0,
) -> ManoeuvreState:
    """The manoeuvre for this step, given the L1 angle η and the distance to the leg's end.

    `along_heading_m` is the distance to the leg's end along the heading (negative once the
    point is behind; the distance itself when not given) and `ground_speed_mps` the speed over
    ground: they decide the arrival of a frozen approach.
    """
    cur = state.manoeuvre
    d = distance_to_end_m
    along = d if along_heading_m is None else along_heading_m
    target: Manoeuvre | None = None
    reason = state.reason
    frozen = state.steer_frozen
    if (
        not frozen
        and not new_leg
        and is_final
        and d < p.steer_freeze_radius_m
        and cur in (Manoeuvre.MOVE, Manoeuvre.APPROACH)
    ):
        frozen = True
        if cur is Manoeuvre.MOVE:  # reached in one step (an estimate jump): approach first
            target, reason = Manoeuvre.APPROACH, Reason.NEAR_FINAL
    if cur is None or new_leg:
        target = _fresh(eta_rad, d, is_final, p)
        frozen = target is Manoeuvre.APPROACH and d < p.steer_freeze_radius_m
        reason = Reason.START if cur is None else Reason.NEW_LEG
    elif cur is Manoeuvre.STOP:
        if not is_final or d > p.stop_exit_radius_m:
            target = _fresh(eta_rad, d, is_final, p)
            reason = Reason.PUSHED_AWAY
    elif frozen:
        # Steering frozen: only the approach's own exits; a large |η| here is the point
        # passing beside the rover, not a heading error to pivot on.
        if not is_final or d > p.approach_exit_radius_m:
            target, reason = Manoeuvre.MOVE, Reason.LEFT_APPROACH
        elif along <= p.stop_radius_m and ground_speed_mps <= p.stopped_speed_mps:
            target, reason = Manoeuvre.STOP, Reason.ARRIVED
    elif is_final and d < p.stop_radius_m:
        target, reason = Manoeuvre.STOP, Reason.ARRIVED
    elif cur is Manoeuvre.ROTATE:
        if abs(eta_rad) < p.rotate_exit_rad:
            target, reason = _driving(d, is_final, p), Reason.ALIGNED
    elif abs(eta_rad) > p.rotate_enter_rad:
        target, reason = Manoeuvre.ROTATE, Reason.HEADING_ERROR
    elif cur is Manoeuvre.MOVE:
        if is_final and d < p.approach_radius_m:
            target, reason = Manoeuvre.APPROACH, Reason.NEAR_FINAL
    elif cur is Manoeuvre.APPROACH and (not is_final or d > p.approach_exit_radius_m):
        target, reason = Manoeuvre.MOVE, Reason.LEFT_APPROACH

    if target is None or (target is cur and not new_leg):
        if frozen is state.steer_frozen:
            return state
        return replace(state, steer_frozen=frozen)
    frozen = frozen and target is Manoeuvre.APPROACH
    sign = state.rotate_sign
    if target is Manoeuvre.ROTATE:
        sign = 1.0 if eta_rad >= 0.0 else -1.0
    count = state.transitions + (0 if target is cur else 1)
    return ManoeuvreState(target, reason, math.copysign(1.0, sign), count, frozen)
