"""Traction control: load-proportional split, limits by load, slip correction (SPEC §8)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_suspension_poses import level_legs

from companion.control.skid import SideTorques
from companion.frames import Euler
from companion.geometry import Wheel
from companion.params import defaults, load_named, load_vehicle
from companion.suspension.loads import geometric_loads
from companion.traction import (
    TractionInputs,
    TractionOutputs,
    TractionParams,
    TractionState,
    slip_ratio,
    step,
    wheel_ground_speed_mps,
    wheel_torque_limit_nm,
)

VEHICLE = load_vehicle()
PARAMS = load_named("tuning/traction.yaml", TractionParams)
R = VEHICLE.wheel.radius_m


# Motion control's own type (contract 2) against the traction core's protocol.
Sides = SideTorques


LOADS = {
    Wheel.REAR_LEFT: 150.0,
    Wheel.FRONT_LEFT: 100.0,
    Wheel.FRONT_RIGHT: 90.0,
    Wheel.REAR_RIGHT: 160.0,
}


def _run(
    params: TractionParams, inputs: TractionInputs, state: TractionState | None = None
) -> tuple[TractionState, TractionOutputs]:
    return step(state or TractionState(), inputs, params, VEHICLE, 0.02)


def test_equal_mode_halves_each_side() -> None:
    params = dataclasses.replace(PARAMS, mode="equal")
    _, out = _run(params, TractionInputs(Sides(10.0, -6.0), LOADS))
    assert out.wheel_torque_nm[Wheel.REAR_LEFT] == out.wheel_torque_nm[Wheel.FRONT_LEFT] == 5.0
    assert out.wheel_torque_nm[Wheel.REAR_RIGHT] == out.wheel_torque_nm[Wheel.FRONT_RIGHT] == -3.0


def test_load_mode_splits_in_proportion_to_load() -> None:
    _, out = _run(PARAMS, TractionInputs(Sides(10.0, -6.0), LOADS))
    assert out.wheel_torque_nm[Wheel.REAR_LEFT] == pytest.approx(10.0 * 150 / 250)
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(10.0 * 100 / 250)
    assert out.wheel_torque_nm[Wheel.FRONT_RIGHT] == pytest.approx(-6.0 * 90 / 250)
    assert out.wheel_torque_nm[Wheel.REAR_RIGHT] == pytest.approx(-6.0 * 160 / 250)
    assert out.status.undelivered_nm == {"left": 0.0, "right": 0.0}


def test_min_share_keeps_a_light_wheel_turning() -> None:
    params = dataclasses.replace(PARAMS, load_floor=0.0)
    loads = {w: (2.0 if w is Wheel.FRONT_LEFT else LOADS[w]) for w in Wheel}
    _, out = _run(params, TractionInputs(Sides(5.0, 0.0), loads))
    # Share clamped at min_share, but no more than μ N r of a 2 N load: the rest goes to the
    # rear wheel of the side.
    cap = PARAMS.friction_coefficient * 2.0 * R
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(cap)
    assert out.wheel_torque_nm[Wheel.REAR_LEFT] == pytest.approx(5.0 - cap)
    assert out.status.undelivered_nm["left"] == pytest.approx(0.0)


def test_a_load_estimate_near_zero_is_floored_at_a_share_of_the_static_load() -> None:
    # An estimate that dips to nothing on one wheel (or below: clipped to 0) must not hand the
    # side's whole torque to the other wheel through the μ N r limit.
    for dip in (2.0, 0.0, -40.0):
        loads = {w: (dip if w is Wheel.FRONT_LEFT else LOADS[w]) for w in Wheel}
        _, out = _run(PARAMS, TractionInputs(Sides(5.0, 0.0), loads))
        floor_n = PARAMS.load_floor * sum(max(0.0, v) for v in loads.values()) / 4
        w_rear = LOADS[Wheel.REAR_LEFT]
        assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(
            5.0 * floor_n / (floor_n + w_rear)
        )
        assert out.status.limit_nm[Wheel.FRONT_LEFT] == pytest.approx(
            PARAMS.friction_coefficient * floor_n * R
        )
        assert out.wheel_torque_nm[Wheel.FRONT_LEFT] > 0.25 * 5.0 * LOADS[Wheel.FRONT_LEFT] / 250


def test_the_share_follows_a_load_step_at_its_rate_limit() -> None:
    # An estimate that jumps from one diagonal to the other moves the split gradually (a side
    # demand the μ N r limits leave alone: 2 N m).
    params = dataclasses.replace(PARAMS, load_time_constant_s=0.0)
    even = {w: 125.0 for w in Wheel}
    swung = {Wheel.REAR_LEFT: 60.0, Wheel.FRONT_LEFT: 190.0, Wheel.FRONT_RIGHT: 60.0,
             Wheel.REAR_RIGHT: 190.0}  # fmt: skip
    dt = 0.02
    demand = Sides(2.0, 2.0)
    state, out = step(TractionState(), TractionInputs(demand, even), params, VEHICLE, dt)
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(1.0)
    front = [out.wheel_torque_nm[Wheel.FRONT_LEFT]]
    for _ in range(40):
        state, out = step(state, TractionInputs(demand, swung), params, VEHICLE, dt)
        front.append(out.wheel_torque_nm[Wheel.FRONT_LEFT])
    steps = np.diff(front)
    assert np.max(np.abs(steps)) == pytest.approx(2.0 * params.share_rate_max_per_s * dt)
    # It gets there: the share of the swung loads, 190 / 250, and the right side's 60 / 250.
    assert front[-1] == pytest.approx(2.0 * 190.0 / 250.0)
    assert out.wheel_torque_nm[Wheel.FRONT_RIGHT] == pytest.approx(2.0 * 60.0 / 250.0)


def test_no_wheel_gets_more_than_its_load_carries() -> None:
    # Left side asks 20 N m: the front wheel's cap is 0.6·100·0.1 = 6 N m, the rear's 9 N m.
    _, out = _run(PARAMS, TractionInputs(Sides(20.0, 3.0), LOADS))
    front_cap = PARAMS.friction_coefficient * 100.0 * R
    rear_cap = PARAMS.friction_coefficient * 150.0 * R
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(front_cap)
    assert out.wheel_torque_nm[Wheel.REAR_LEFT] == pytest.approx(rear_cap)
    assert out.status.undelivered_nm["left"] == pytest.approx(20.0 - front_cap - rear_cap)
    # Shares follow the loads, so do the caps: below them nothing is clipped.
    _, out = _run(PARAMS, TractionInputs(Sides(14.5, 0.0), LOADS))
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(14.5 * 100 / 250)


def test_motor_limit_caps_even_without_traction_control() -> None:
    params = dataclasses.replace(PARAMS, mode="equal", wheel_torque_max_nm=100.0)
    limit = wheel_torque_limit_nm(params, VEHICLE)
    m = VEHICLE.wheel_motor
    assert limit == pytest.approx(
        m.torque_constant_nm_per_a * m.current_limit_a * m.gear_ratio * m.efficiency
    )
    _, out = _run(params, TractionInputs(Sides(200.0, -200.0), LOADS))
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(limit)
    assert out.wheel_torque_nm[Wheel.REAR_RIGHT] == pytest.approx(-limit)


def test_ground_speed_and_slip_ratio_conventions() -> None:
    # A clockwise turn (ω > 0 about z down) speeds up the left wheels: v_x + c·ω.
    c = VEHICLE.half_track_m
    assert wheel_ground_speed_mps(VEHICLE, Wheel.FRONT_LEFT, 0.3, 0.2) == pytest.approx(
        0.3 + c * 0.2
    )
    assert wheel_ground_speed_mps(VEHICLE, Wheel.REAR_RIGHT, 0.3, 0.2) == pytest.approx(
        0.3 - c * 0.2
    )
    assert slip_ratio(0.5, 0.4, 0.05) == pytest.approx(0.2)
    assert slip_ratio(0.3, 0.4, 0.05) == pytest.approx(-0.25)
    assert slip_ratio(0.01, 0.02, 0.05) is None


def test_slip_moves_torque_off_the_spinning_wheel_with_its_time_constant() -> None:
    slip = PARAMS.slip
    # Front-left spins at 0.5 m/s over ground moving at 0.3 m/s: slip 0.4, over threshold.
    spin = {w: 0.3 / R for w in Wheel}
    spin[Wheel.FRONT_LEFT] = 0.5 / R
    inputs = TractionInputs(Sides(10.0, 10.0), LOADS, spin, body_speed_mps=0.3, yaw_rate_radps=0.0)
    target = max(slip.min_factor, 1.0 - slip.gain * (0.4 - slip.threshold))
    state = TractionState()
    dt = 0.02
    for _ in range(10):
        state, out = step(state, inputs, PARAMS, VEHICLE, dt)
    alpha = dt / (slip.time_constant_s + dt)
    expected_factor = target + (1.0 - target) * (1.0 - alpha) ** 10
    assert out.status.slip_factor[Wheel.FRONT_LEFT] == pytest.approx(expected_factor)
    assert out.status.slip_ratio[Wheel.FRONT_LEFT] == pytest.approx(0.4)
    w_front = 100.0 * expected_factor
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(10.0 * w_front / (w_front + 150))
    assert out.status.slip_factor[Wheel.REAR_LEFT] == 1.0
    # Slip against the torque (a wheel dragged while braking the other way) is not penalised.
    braking = dataclasses.replace(inputs, side_torque=Sides(-10.0, -10.0))
    _, out = step(TractionState(), braking, PARAMS, VEHICLE, dt)
    assert out.status.slip_factor[Wheel.FRONT_LEFT] == 1.0


def test_without_speed_measurements_there_is_no_slip_correction() -> None:
    spin = {w: 10.0 for w in Wheel}
    state, out = _run(PARAMS, TractionInputs(Sides(10.0, 10.0), LOADS, spin))
    assert all(v is None for v in out.status.slip_ratio.values())
    assert all(f == 1.0 for f in state.slip_factor.values())


def test_load_estimate_is_low_passed() -> None:
    state, _ = _run(PARAMS, TractionInputs(Sides(1.0, 1.0), LOADS))
    doubled = {w: 2.0 * LOADS[w] for w in Wheel}
    state, _ = _run(PARAMS, TractionInputs(Sides(1.0, 1.0), doubled), state)
    assert state.load_n is not None
    k = 0.02 / (PARAMS.load_time_constant_s + 0.02)
    assert state.load_n[Wheel.REAR_LEFT] == pytest.approx(150.0 + k * 150.0)


def test_pivot_pose_of_the_thesis_lowers_torque_on_the_opened_legs() -> None:
    # Thesis §5.1 / SPEC §8: a counter-clockwise turn on the spot opens legs 1 and 4 and
    # closes 2 and 3; the opened wheels' semi-wheelbases grow, their load drops, and traction
    # control gives them less torque than the equal split.
    nominal = VEHICLE.leg.alpha_nominal_rad
    drop = 0.30
    alphas = {
        Wheel.REAR_LEFT: nominal + math.radians(8.0),
        Wheel.REAR_RIGHT: nominal + math.radians(8.0),
        Wheel.FRONT_LEFT: nominal - math.radians(8.0),
        Wheel.FRONT_RIGHT: nominal - math.radians(8.0),
    }
    legs = level_legs(VEHICLE, alphas, drop)
    base = level_legs(VEHICLE, {w: nominal for w in Wheel}, drop)
    level = Euler(0.0, 0.0, 0.0)
    pivot = geometric_loads(VEHICLE, legs, level).normal_load_n
    still = geometric_loads(VEHICLE, base, level).normal_load_n
    for w in (Wheel.REAR_LEFT, Wheel.REAR_RIGHT):
        assert pivot[w] < still[w] - 5.0
    sides = Sides(-8.0, 8.0)  # counter-clockwise: left back, right forward
    _, tc = _run(PARAMS, TractionInputs(sides, pivot))
    _, eq = _run(dataclasses.replace(PARAMS, mode="equal"), TractionInputs(sides, pivot))
    for w in (Wheel.REAR_LEFT, Wheel.REAR_RIGHT):
        assert abs(tc.wheel_torque_nm[w]) < abs(eq.wheel_torque_nm[w])


def test_gains_come_from_the_params_file() -> None:
    assert defaults(TractionParams) == PARAMS
    changed = dataclasses.replace(PARAMS, min_share=0.45)
    _, out = _run(changed, TractionInputs(Sides(10.0, 10.0), LOADS))
    assert out.wheel_torque_nm[Wheel.FRONT_LEFT] == pytest.approx(4.5)
