"""Traction control core: each side's torque split between its front and rear wheel.

Thesis §5.1 / SPEC §8: from the thrust each side needs, split the torque between the side's
front and rear wheel in proportion to their normal loads, so the lightly loaded wheel does not
spin. Two additions a rover on loose sand needs:

- slip correction: a wheel whose encoder speed runs ahead of its ground speed in the direction
  it is driven (slip ratio s = (rω − v) / max(|rω|, |v|)) loses share to its neighbour, through
  a first-order factor so one noisy reading does not flick the torque across;
- limits by load: no wheel is asked for more than μ·N·r (what its contact can transmit) nor
  more than its motor gives; what one wheel cannot take goes to the other wheel of the side,
  and what neither can take is not commanded (the status says so);
- robustness to the estimate: the load estimate is a model's answer, and at a manoeuvre's
  hand-over (a pivot's side torques reversing while the wheels spin up) it can swing between
  the diagonals within a tenth of a second. A wheel on the ground is never taken to carry less
  than `load_floor` of the static share (Σ N / 4), so no estimate that dips hands a side's
  whole torque to one wheel through the μ N r limit, and each side's front share moves at most
  `share_rate_max_per_s`, so the split follows a load shift (a pivot's takes a second) but not
  an estimate's jump. Traction control then only ever moves torque gradually between the two
  wheels of a side; the hip feed-forward of the drive forces follows without a step.

With `mode: equal` (traction control off) each wheel gets half its side's torque, within the
motor limit only: the contract's equal split.

Pure: `step(state, inputs, params, vehicle, dt_s) -> (state, outputs)`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from companion.traction.params import TractionParams

__all__ = [
    "SIDES",
    "SideTorqueDemand",
    "TractionInputs",
    "TractionOutputs",
    "TractionState",
    "TractionStatus",
    "slip_ratio",
    "step",
    "wheel_ground_speed_mps",
    "wheel_torque_limit_nm",
]

_WHEELS = tuple(Wheel)  # iterating the enum class itself costs a generator per loop

# (rear, front) of each side.
SIDES: dict[str, tuple[Wheel, Wheel]] = {
    "left": (Wheel.REAR_LEFT, Wheel.FRONT_LEFT),
    "right": (Wheel.REAR_RIGHT, Wheel.FRONT_RIGHT),
}


class SideTorqueDemand(Protocol):
    """Motion control's per-side torque demand (contract 2: `SideTorques`)."""

    @property
    def left_nm(self) -> float: ...

    @property
    def right_nm(self) -> float: ...


@dataclass(frozen=True)
class TractionInputs:
    side_torque: SideTorqueDemand
    normal_load_n: Mapping[Wheel, float]  # e.g. `LoadEstimate.normal_load_n`
    wheel_spin_radps: Mapping[Wheel, float] | None = None  # encoders, + rolling forward
    body_speed_mps: float | None = None  # estimated forward ground speed, body x
    yaw_rate_radps: float | None = None  # about body z (down): clockwise seen from above


@dataclass(frozen=True)
class TractionState:
    load_n: Mapping[Wheel, float] | None = None  # low-passed loads
    front_share: Mapping[str, float] | None = None  # each side's last front share
    slip_factor: Mapping[Wheel, float] = field(default_factory=lambda: {w: 1.0 for w in Wheel})


@dataclass(frozen=True)
class TractionStatus:
    mode: str
    share: dict[Wheel, float]  # fraction of its side's demand given to each wheel
    limit_nm: dict[Wheel, float]
    slip_ratio: dict[Wheel, float | None]  # None where slip was not measurable
    slip_factor: dict[Wheel, float]
    undelivered_nm: dict[str, float]  # side demand the limits did not allow


@dataclass(frozen=True)
class TractionOutputs:
    wheel_torque_nm: dict[Wheel, float]
    status: TractionStatus


def wheel_torque_limit_nm(params: TractionParams, vehicle: VehicleParams) -> float:
    """The tuning limit, capped by what the wheel motor gives at the RoboClaw current limit."""
    m = vehicle.wheel_motor
    stall = m.torque_constant_nm_per_a * m.current_limit_a * m.gear_ratio * m.efficiency
    return min(params.wheel_torque_max_nm, stall)


def wheel_ground_speed_mps(
    vehicle: VehicleParams, wheel: Wheel, body_speed_mps: float, yaw_rate_radps: float
) -> float:
    """Ground speed of a wheel's contact along body x: v_x − ω·y (FRD, ω about z down)."""
    return body_speed_mps - yaw_rate_radps * wheel.y_sign * vehicle.half_track_m


def slip_ratio(rim_speed_mps: float, ground_speed_mps: float, min_speed_mps: float) -> float | None:
    """(rω − v) / max(|rω|, |v|): +1 spinning in place, −1 locked and dragged; None if slow."""
    scale = max(abs(rim_speed_mps), abs(ground_speed_mps))
    if scale < min_speed_mps:
        return None
    return (rim_speed_mps - ground_speed_mps) / scale


def _lowpass(previous: float, target: float, time_constant_s: float, dt_s: float) -> float:
    if dt_s <= 0.0:
        return previous
    if time_constant_s <= 0.0:
        return target
    return previous + (target - previous) * dt_s / (time_constant_s + dt_s)


def step(
    state: TractionState,
    inputs: TractionInputs,
    params: TractionParams,
    vehicle: VehicleParams,
    dt_s: float,
) -> tuple[TractionState, TractionOutputs]:
    raw = {w: max(0.0, float(inputs.normal_load_n[w])) for w in _WHEELS}
    if state.load_n is None:
        filtered = raw
    else:
        filtered = {
            w: _lowpass(state.load_n[w], raw[w], params.load_time_constant_s, dt_s) for w in _WHEELS
        }
    # The floor: a fraction of the static share, Σ N / 4 (the estimate keeps Σ N = weight).
    floor_n = params.load_floor * sum(filtered.values()) / len(_WHEELS)
    loads = {w: max(floor_n, filtered[w]) for w in _WHEELS}
    radius = vehicle.wheel.radius_m
    motor_limit = wheel_torque_limit_nm(params, vehicle)
    demand = {"left": inputs.side_torque.left_nm, "right": inputs.side_torque.right_nm}
    load_mode = params.mode == "load"

    # Slip from the last tick's measurements, against the torque's direction now.
    slip: dict[Wheel, float | None] = dict.fromkeys(_WHEELS)
    factor = dict(state.slip_factor)
    measurable = (
        inputs.wheel_spin_radps is not None
        and inputs.body_speed_mps is not None
        and inputs.yaw_rate_radps is not None
    )
    for side, pair in SIDES.items():
        for w in pair:
            target = 1.0
            if measurable and load_mode and params.slip.enabled:
                assert inputs.wheel_spin_radps is not None  # narrowed by `measurable`
                assert inputs.body_speed_mps is not None and inputs.yaw_rate_radps is not None
                ground = wheel_ground_speed_mps(
                    vehicle, w, inputs.body_speed_mps, inputs.yaw_rate_radps
                )
                s = slip_ratio(
                    radius * inputs.wheel_spin_radps[w], ground, params.slip.min_speed_mps
                )
                slip[w] = s
                if s is not None and s * demand[side] > 0.0:
                    excess = abs(s) - params.slip.threshold
                    if excess > 0.0:
                        target = max(params.slip.min_factor, 1.0 - params.slip.gain * excess)
            factor[w] = _lowpass(factor[w], target, params.slip.time_constant_s, dt_s)

    torque: dict[Wheel, float] = {}
    share: dict[Wheel, float] = {}
    limit: dict[Wheel, float] = {}
    undelivered: dict[str, float] = {}
    shares: dict[str, float] = {}
    for side, (rear, front) in SIDES.items():
        total = demand[side]
        if load_mode:
            w_rear, w_front = loads[rear] * factor[rear], loads[front] * factor[front]
            front_share = w_front / (w_rear + w_front) if w_rear + w_front > 0.0 else 0.5
            front_share = min(max(front_share, params.min_share), 1.0 - params.min_share)
            if state.front_share is not None and params.share_rate_max_per_s > 0.0:
                step_max = params.share_rate_max_per_s * max(0.0, dt_s)
                last = state.front_share[side]
                front_share = min(max(front_share, last - step_max), last + step_max)
            for w in (rear, front):
                limit[w] = min(motor_limit, params.friction_coefficient * loads[w] * radius)
        else:
            front_share = 0.5
            limit[rear] = limit[front] = motor_limit
        shares[side] = front_share
        want = {front: front_share * total, rear: (1.0 - front_share) * total}
        # What one wheel cannot carry goes to the other, up to its own limit.
        for a, b in ((front, rear), (rear, front)):
            excess = abs(want[a]) - limit[a]
            if excess > 0.0:
                sign = 1.0 if want[a] > 0.0 else -1.0
                want[a] = sign * limit[a]
                want[b] += sign * excess
        for w in (rear, front):
            torque[w] = max(-limit[w], min(limit[w], want[w]))
            share[w] = (
                torque[w] / total
                if total != 0.0
                else (front_share if w is front else 1.0 - front_share)
            )
        undelivered[side] = total - torque[rear] - torque[front]

    status = TractionStatus(
        mode=params.mode,
        share=share,
        limit_nm=limit,
        slip_ratio=slip,
        slip_factor=dict(factor),
        undelivered_nm=undelivered,
    )
    new_state = TractionState(load_n=filtered, front_share=shares, slip_factor=factor)
    return new_state, TractionOutputs(torque, status)
