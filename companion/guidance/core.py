"""The guidance core the 50 Hz loop calls: L1 on the current leg plus the manoeuvre logic.

Pure: `step(state, inputs, params, dt_s) -> (state, output)`, with `GuidanceCore` a thin
stateful wrapper. Inputs are the state estimate from any source (NED position, yaw, ground
velocity, yaw rate) and the leg the mission logic has chosen (start, end, whether the end is
the final point, the cruise speed limit). The output is the command for the motion controller
and the status record for the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from companion.guidance.l1 import L1Inputs, L1State, TrackMode, l1_step
from companion.guidance.manoeuvre import Manoeuvre, ManoeuvreState, Reason, next_manoeuvre
from companion.guidance.params import GuidanceParams, ManoeuvreParams
from companion.guidance.vec import Ne, dot, norm, sub, unit_from_bearing

__all__ = ["GuidanceCore", "GuidanceInputs", "GuidanceOutput", "GuidanceState", "step"]


@dataclass(frozen=True)
class GuidanceInputs:
    position_ne_m: Ne  # NED north, east of the vehicle about home
    yaw_rad: float  # clockwise from north
    ground_velocity_ne_mps: Ne
    yaw_rate_radps: float  # FRD, clockwise-positive
    leg_start_ne_m: Ne
    leg_end_ne_m: Ne
    is_final: bool  # the leg's end is the last point: approach and stop there
    speed_limit_mps: float  # the mission's cruise speed (DO_CHANGE_SPEED), already clamped


@dataclass(frozen=True)
class GuidanceState:
    l1: L1State = field(default_factory=L1State)
    manoeuvre: ManoeuvreState = field(default_factory=ManoeuvreState)
    # From a pivot until MOVE's speed is reached: L1 sized for that speed (`_planned_speed`).
    drive_away: bool = False


@dataclass(frozen=True)
class GuidanceOutput:
    """Command and status record of one guidance step."""

    manoeuvre: Manoeuvre
    reason: Reason  # of the last transition
    changed: bool  # the manoeuvre changed on this step
    speed_cmd_mps: float
    yaw_rate_cmd_radps: float
    eta_rad: float
    crosstrack_m: float  # right of the track positive
    along_track_m: float
    distance_to_end_m: float
    l1_m: float
    track_mode: TrackMode
    reference_ne_m: Ne
    xtrack_integrator_rad: float
    braking: bool  # ROTATE waiting for standstill before it turns, or a frozen APPROACH abeam
    steer_frozen: bool  # APPROACH within steer_freeze_radius: heading held, braking on along
    along_heading_m: float  # distance to the leg's end along the heading
    ground_speed_mps: float
    yaw_rate_radps: float


def _approach_speed(d_m: float, params: GuidanceParams) -> float:
    m = params.manoeuvre
    # Braking profile v = sqrt(2 a d) to the stop radius, floored so the rover does arrive.
    profile = math.sqrt(2.0 * m.approach_decel_mps2 * max(d_m - m.stop_radius_m, 0.0))
    return min(m.approach_speed_mps, max(m.approach_min_speed_mps, profile))


def _move_speed(eta_rad: float, speed_limit_mps: float, m: ManoeuvreParams) -> float:
    cruise = min(m.cruise_speed_mps, speed_limit_mps)
    # Slow down while pointing away from the path: L1 shortens with speed (period mode),
    # so the rover turns onto the track on a tighter arc and overshoots it less.
    return cruise * max(m.turn_speed_floor, math.cos(min(abs(eta_rad), 0.5 * math.pi)))


def _planned_speed(
    state: GuidanceState, ground_speed_mps: float, speed_limit_mps: float, m: ManoeuvreParams
) -> float:
    """The speed L1 is sized for besides the ground speed (0: the ground speed alone).

    In a pivot and in the MOVE after it until the rover reaches MOVE's speed: the speed MOVE
    asks at the last η. Sized for the floor's speed at rest instead, L1 puts the intercept at
    the capture angle while the pivot aims, then swings it back as the rover speeds up and L1
    grows: an S-turn at speed, the yaw-rate command reversing under full side torque. On the
    PyBullet thesis run with the filter, seed 8 (0.28 m of cross-track at the pivot's end)
    rolled 1.52 deg there and took 43.88 s; so sized, 0.33 deg and 42.46 s (guidance.yaml).
    """
    if not state.drive_away:
        return 0.0
    planned = _move_speed(state.l1.last_eta_rad, speed_limit_mps, m)
    if state.manoeuvre.manoeuvre is Manoeuvre.MOVE and ground_speed_mps >= planned:
        return 0.0  # up to speed: L1 follows the ground speed again
    return planned


def _along_heading_m(inputs: GuidanceInputs) -> float:
    """Distance to the leg's end along the heading: where the rover passes closest to it."""
    return dot(sub(inputs.leg_end_ne_m, inputs.position_ne_m), unit_from_bearing(inputs.yaw_rad))


def _check_finite(inputs: GuidanceInputs) -> None:
    for name in ("position_ne_m", "ground_velocity_ne_mps", "leg_start_ne_m", "leg_end_ne_m"):
        value = getattr(inputs, name)
        if not (math.isfinite(value[0]) and math.isfinite(value[1])):
            raise ValueError(f"guidance step: {name} = {value} is not finite")
    for name in ("yaw_rad", "yaw_rate_radps", "speed_limit_mps"):
        if not math.isfinite(getattr(inputs, name)):
            raise ValueError(f"guidance step: {name} = {getattr(inputs, name)} is not finite")


def step(
    state: GuidanceState, inputs: GuidanceInputs, params: GuidanceParams, dt_s: float
) -> tuple[GuidanceState, GuidanceOutput]:
    if not dt_s > 0.0:
        raise ValueError(f"guidance step: dt_s must be positive, got {dt_s}")
    _check_finite(inputs)
    if not inputs.speed_limit_mps >= 0.0:
        raise ValueError(
            f"guidance step: speed_limit_mps must be >= 0, got {inputs.speed_limit_mps}"
        )
    leg = (inputs.leg_start_ne_m, inputs.leg_end_ne_m)
    new_leg = state.l1.leg is not None and state.l1.leg != leg
    m = params.manoeuvre
    ground_speed = norm(inputs.ground_velocity_ne_mps)
    planned = _planned_speed(state, ground_speed, inputs.speed_limit_mps, m)
    l1_state, l1 = l1_step(
        state.l1,
        L1Inputs(
            inputs.position_ne_m,
            inputs.ground_velocity_ne_mps,
            inputs.yaw_rad,
            inputs.leg_start_ne_m,
            inputs.leg_end_ne_m,
            planned,
        ),
        params.l1,
        dt_s,
    )
    along_heading = _along_heading_m(inputs)
    m_state = next_manoeuvre(
        state.manoeuvre,
        l1.eta_rad,
        l1.distance_to_end_m,
        inputs.is_final,
        new_leg,
        m,
        along_heading_m=along_heading,
        ground_speed_mps=ground_speed,
    )
    man = m_state.manoeuvre
    assert man is not None
    braking = False
    if man is Manoeuvre.ROTATE:
        # On the spot from standstill: brake first if the rover still rolls (SPEC §6).
        speed, yaw_rate = 0.0, m_state.rotate_sign * m.rotate_rate_radps
        if ground_speed > params.l1.min_speed_mps:
            braking, yaw_rate = True, 0.0
    elif man is Manoeuvre.STOP:
        speed, yaw_rate = 0.0, 0.0
    elif m_state.steer_frozen:
        # On top of the point: hold the heading and brake on the distance along it, so the
        # rover stops abeam of the point (ArduPilot's Rover stops steering by the bearing to a
        # destination it has reached). STOP follows once at rest there.
        yaw_rate = 0.0
        braking = along_heading <= m.stop_radius_m
        cruise = min(m.cruise_speed_mps, inputs.speed_limit_mps)
        speed = 0.0 if braking else min(cruise, _approach_speed(along_heading, params))
    else:
        cruise = _move_speed(l1.eta_rad, inputs.speed_limit_mps, m)
        if man is Manoeuvre.APPROACH:
            cruise = min(cruise, _approach_speed(l1.distance_to_end_m, params))
        speed = cruise
        yaw_rate = max(-m.max_yaw_rate_radps, min(m.max_yaw_rate_radps, l1.yaw_rate_radps))
    out = GuidanceOutput(
        manoeuvre=man,
        reason=m_state.reason,
        changed=m_state.manoeuvre is not state.manoeuvre.manoeuvre,
        speed_cmd_mps=speed,
        yaw_rate_cmd_radps=yaw_rate,
        eta_rad=l1.eta_rad,
        crosstrack_m=l1.crosstrack_m,
        along_track_m=l1.along_track_m,
        distance_to_end_m=l1.distance_to_end_m,
        l1_m=l1.l1_m,
        track_mode=l1.mode,
        reference_ne_m=l1.reference_ne_m,
        xtrack_integrator_rad=l1_state.xtrack_integrator_rad,
        braking=braking,
        steer_frozen=m_state.steer_frozen,
        along_heading_m=along_heading,
        ground_speed_mps=ground_speed,
        yaw_rate_radps=inputs.yaw_rate_radps,
    )
    drive_away = man is Manoeuvre.ROTATE or (man is Manoeuvre.MOVE and planned > 0.0)
    return GuidanceState(l1_state, m_state, drive_away), out


class GuidanceCore:
    """Stateful wrapper over `step` for the control loop."""

    def __init__(self, params: GuidanceParams) -> None:
        self.params = params
        self.state = GuidanceState()

    def update(self, inputs: GuidanceInputs, dt_s: float) -> GuidanceOutput:
        self.state, out = step(self.state, inputs, self.params, dt_s)
        return out

    def reset(self) -> None:
        """Forget the leg and the manoeuvre (e.g. on disarm or a mode change)."""
        self.state = GuidanceState()
