"""L1 path following (Park, Deyst, How 2004), with ArduPilot's refinements (SPEC §6, §13).

A reference point lies on the leg at distance L1 from the vehicle; η is the clockwise angle
from the vehicle's course to the line of sight to it, and the commanded lateral acceleration
and yaw rate are (SPEC §6, thesis §4.1)

    a = K V² / L1 · sin η,   ω = a / V = K V / L1 · sin η,   K = 4ζ² (= 2 for ζ = 1/√2)

which is the centripetal acceleration of the circle through the vehicle and the reference
point (L1 = 2 R sin η). As ArduPilot's AP_L1_Control does: L1 = ζ T V / π (or a fixed
distance) with a floor; η is split into the course angle to the track (η₂) and the track angle
to the reference point (η₁ = −asin(e / L1), e the cross-track error, right of the track
positive), η₁ limited to the capture angle when far off the track; a small integrator on η₁
removes a steady offset; far behind the start point the vehicle aims at the start point.
Beyond ArduPilot: within L1 of the end point the reference point is the end point itself
(L1 shrinks to the distance left, as in the thesis), and past the end point the vehicle aims
back at it. At standstill the heading stands in for the course. L1 is sized for the larger
of the ground speed and a planned speed the caller may give (the drive a pivot hands over to).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from companion.guidance.params import L1Params
from companion.guidance.vec import (
    Ne,
    add,
    angle_cw,
    cross,
    dot,
    norm,
    scale,
    sub,
    unit_from_bearing,
)

__all__ = [
    "L1Inputs",
    "L1Output",
    "L1State",
    "TrackMode",
    "l1_distance_m",
    "l1_step",
    "l1_yaw_rate",
]

# Below this a leg or a vector has no direction (m).
_NO_LENGTH_M = 1e-6


class TrackMode(Enum):
    LINE = "line"  # the reference point on the leg, L1 ahead
    TO_END = "to_end"  # within L1 of the end point (or past it): aim at the end point
    TO_START = "to_start"  # far behind the start point: aim at the start point


@dataclass(frozen=True)
class L1State:
    xtrack_integrator_rad: float = 0.0
    leg: tuple[Ne, Ne] | None = None  # the leg the integrator belongs to
    last_eta_rad: float = 0.0


@dataclass(frozen=True)
class L1Inputs:
    position_ne_m: Ne
    ground_velocity_ne_mps: Ne
    yaw_rad: float
    leg_start_ne_m: Ne
    leg_end_ne_m: Ne
    # The speed the vehicle is about to drive at (0: none). L1 is sized for the larger of it
    # and the ground speed, so a pivot aims at the intercept the drive after it will keep.
    planned_speed_mps: float = 0.0


@dataclass(frozen=True)
class L1Output:
    eta_rad: float  # clockwise from the course to the reference point, (-π, π]
    yaw_rate_radps: float  # K V / L1 sin η, |η| limited to 90° (a full-lock turn)
    lateral_accel_mps2: float
    l1_m: float  # the L1 distance in use (the distance to the end point in TO_END)
    crosstrack_m: float  # signed distance from the leg's line, right of the track positive
    along_track_m: float  # progress from the start point along the leg
    distance_to_end_m: float
    mode: TrackMode
    reference_ne_m: Ne
    speed_mps: float  # the speed the law used (floored)
    course_from_heading: bool  # True when the speed was too low for a course


def l1_distance_m(params: L1Params, speed_mps: float) -> float:
    """L1 from the period and damping (ArduPilot: ζ T V / π) or the fixed distance."""
    if params.mode == "distance":
        return max(params.distance_m, params.min_distance_m)
    return max(params.damping * params.period_s * speed_mps / math.pi, params.min_distance_m)


def l1_yaw_rate(params: L1Params, speed_mps: float, l1_m: float, eta_rad: float) -> float:
    """ω = 4ζ² V / L1 · sin η, with |η| limited to 90° as AP_L1_Control does."""
    eta = max(-0.5 * math.pi, min(0.5 * math.pi, eta_rad))
    return 4.0 * params.damping**2 * speed_mps / l1_m * math.sin(eta)


def _prevent_indecision(eta_rad: float, last_eta_rad: float, limit_rad: float) -> float:
    # Pointing almost exactly away from the reference point, noise flips η between +π and −π
    # each step; keep turning the way we were (ArduPilot's _prevent_indecision).
    if abs(eta_rad) > limit_rad and eta_rad * last_eta_rad < 0.0:
        return math.copysign(abs(eta_rad), last_eta_rad)
    return eta_rad


def l1_step(
    state: L1State, inputs: L1Inputs, params: L1Params, dt_s: float
) -> tuple[L1State, L1Output]:
    """One guidance update; `dt_s` is only used by the cross-track integrator."""
    p, a, b = inputs.position_ne_m, inputs.leg_start_ne_m, inputs.leg_end_ne_m
    speed = norm(inputs.ground_velocity_ne_mps)
    from_heading = speed < params.min_speed_mps
    course = (
        unit_from_bearing(inputs.yaw_rad)
        if from_heading
        else scale(inputs.ground_velocity_ne_mps, 1.0 / speed)
    )
    v = max(speed, params.min_speed_mps)
    # For the speed about to be driven: a pivot aims where the drive will (core._planned_speed).
    l1 = l1_distance_m(params, max(v, inputs.planned_speed_mps))

    integrator = state.xtrack_integrator_rad
    if state.leg != (a, b) or params.xtrack_i_gain_per_s == 0.0:
        integrator = 0.0  # a new leg (or the integrator off): start again from zero

    ab = sub(b, a)
    leg_length = norm(ab)
    to_end = sub(b, p)
    d_end = norm(to_end)
    if leg_length >= _NO_LENGTH_M:
        track = scale(ab, 1.0 / leg_length)
    elif d_end >= _NO_LENGTH_M:
        track = scale(to_end, 1.0 / d_end)  # zero-length leg: head straight for the point
    else:
        track = unit_from_bearing(inputs.yaw_rad)  # on the point of a zero-length leg
    rel = sub(p, a)
    xtrack = cross(track, rel)  # right of the track positive
    along = dot(rel, track)
    d_start = norm(rel)

    if d_end <= l1 or along >= leg_length:
        mode = TrackMode.TO_END
        los = to_end if d_end >= _NO_LENGTH_M else track
        l1_used = max(d_end, _NO_LENGTH_M)
        eta = angle_cw(course, los)
        reference = b
    elif d_start > l1 and along < math.cos(params.behind_start_angle_rad) * d_start:
        mode = TrackMode.TO_START
        los = sub(a, p)
        l1_used = l1
        eta = angle_cw(course, los)
        reference = a
    else:
        mode = TrackMode.LINE
        eta2 = angle_cw(course, track)
        sin_capture = math.sin(params.capture_angle_rad)
        eta1 = -math.asin(max(-sin_capture, min(sin_capture, xtrack / l1)))
        if abs(eta1) < params.xtrack_i_window_rad:
            lim = params.xtrack_i_limit_rad
            integrator = max(-lim, min(lim, integrator + eta1 * params.xtrack_i_gain_per_s * dt_s))
        eta1 += integrator
        eta = math.remainder(eta2 + eta1, 2.0 * math.pi)
        l1_used = l1
        los_bearing = math.atan2(track[1], track[0]) + eta1
        reference = add(p, scale(unit_from_bearing(los_bearing), l1))

    eta = _prevent_indecision(eta, state.last_eta_rad, params.indecision_angle_rad)
    yaw_rate = l1_yaw_rate(params, v, l1_used, eta)
    out = L1Output(
        eta_rad=eta,
        yaw_rate_radps=yaw_rate,
        lateral_accel_mps2=yaw_rate * v,
        l1_m=l1_used,
        crosstrack_m=xtrack,
        along_track_m=along,
        distance_to_end_m=d_end,
        mode=mode,
        reference_ne_m=reference,
        speed_mps=v,
        course_from_heading=from_heading,
    )
    return L1State(integrator, (a, b), eta), out
