"""Motion controller (SPEC §6): command limits, ICR bound, signs, gain scheduling, STOP."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from companion.control.motion import MotionController, MotionInputs, MotionState, step
from companion.control.params import ControlParams
from companion.geometry import nominal_geometry
from companion.guidance.manoeuvre import Manoeuvre
from companion.params import ParamError, load_named, load_vehicle

CP = load_named("tuning/control.yaml", ControlParams)
VEHICLE = load_vehicle()
GEO = nominal_geometry(VEHICLE)
DT = 0.02
# the command limits seen without the speed setpoint ramp in the way
NO_RAMP = dataclasses.replace(
    CP, limits=dataclasses.replace(CP.limits, accel_mps2=0.0, decel_mps2=0.0)
)


def inp(
    v: float = 0.0,
    w: float = 0.0,
    mv: float = 0.0,
    mw: float = 0.0,
    man: Manoeuvre = Manoeuvre.MOVE,
) -> MotionInputs:
    return MotionInputs(v, w, mv, mw, man)


def test_signs_turn_clockwise_means_left_pushes() -> None:
    ctrl = MotionController(CP, VEHICLE)
    out = ctrl.update(inp(0.3, 0.4, 0.3, 0.0), DT)
    assert out.steering_pwm_us > CP.mixer.neutral_pwm_us
    assert out.torques.left_nm > out.torques.right_nm
    out = ctrl.update(inp(0.5, 0.0, 0.2, 0.0), DT)
    assert out.throttle_pwm_us > CP.mixer.neutral_pwm_us
    lo = CP.mixer.neutral_pwm_us - CP.mixer.half_range_pwm_us
    hi = CP.mixer.neutral_pwm_us + CP.mixer.half_range_pwm_us
    for _ in range(200):
        out = ctrl.update(inp(0.5, -3.0, -0.5, 2.0), DT)
        assert lo <= out.throttle_pwm_us <= hi and lo <= out.steering_pwm_us <= hi


def test_command_limits_keep_the_turn() -> None:
    ctrl = MotionController(NO_RAMP, VEHICLE)
    out = ctrl.update(inp(0.9, 0.0), DT)
    assert out.speed_cmd_mps == CP.limits.max_speed_mps
    out = ctrl.update(inp(0.5, 1.5), DT)  # sides would need 0.5 + 0.35·1.5 > 0.7 m/s
    assert out.yaw_rate_cmd_radps == 1.5
    assert out.speed_cmd_mps == pytest.approx(CP.limits.max_side_speed_mps - GEO.half_track_m * 1.5)


def test_commanded_icr_stays_inside_the_wheelbase() -> None:
    rng = random.Random(31)
    # even a commanded x_ICR set outside the axles is pulled back inside by the margin
    for icr in (0.0, 0.2, 0.9, -0.8):
        params = dataclasses.replace(CP, limits=dataclasses.replace(CP.limits, icr_x_m=icr))
        st = MotionState()
        for _ in range(200):
            st, out = step(st, inp(rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0)), params, GEO, DT)
            if out.yaw_rate_cmd_radps != 0.0:
                assert out.icr_x_cmd_m is not None
                m = CP.limits.icr_margin_m
                assert -GEO.rear_axle_m + m - 1e-12 <= out.icr_x_cmd_m
                assert out.icr_x_cmd_m <= GEO.front_axle_m - m + 1e-12


def test_saturation_keeps_yaw_authority() -> None:
    ctrl = MotionController(CP, VEHICLE)
    for _ in range(100):  # full throttle demand and full turn demand at once
        out = ctrl.update(inp(0.5, -1.5, -0.5, 1.5), DT)
    full = 2.0 * CP.mixer.full_scale_wheel_torque_nm
    assert out.throttle_limited
    assert (out.torques.right_nm - out.torques.left_nm) / 2.0 == pytest.approx(full, rel=1e-9)


def test_bumpless_manoeuvre_change() -> None:
    # APPROACH gains very different from MOVE's: the switch must not kick the outputs.
    approach_speed = dataclasses.replace(CP.speed.approach, kp_us_per_mps=900.0, ki_us_per_m=50.0)
    approach_yaw = dataclasses.replace(
        CP.yaw_rate.approach, kp_us_per_radps=900.0, ki_us_per_rad=50.0
    )
    params = dataclasses.replace(
        CP,
        speed=dataclasses.replace(CP.speed, approach=approach_speed),
        yaw_rate=dataclasses.replace(CP.yaw_rate, approach=approach_yaw),
    )
    ctrl = MotionController(params, VEHICLE)
    for _ in range(150):
        before = ctrl.update(inp(0.35, 0.1, 0.3, 0.08, Manoeuvre.MOVE), DT)
    after = ctrl.update(inp(0.35, 0.1, 0.3, 0.08, Manoeuvre.APPROACH), DT)
    # same command, same measurement: only one step of integration apart
    assert after.throttle_pwm_us == pytest.approx(before.throttle_pwm_us, abs=1.0)
    assert after.steering_pwm_us == pytest.approx(before.steering_pwm_us, abs=1.0)
    # a fresh controller with the APPROACH gains would have answered very differently
    fresh = MotionController(params, VEHICLE).update(
        inp(0.35, 0.1, 0.3, 0.08, Manoeuvre.APPROACH), DT
    )
    assert abs(fresh.throttle_pwm_us - before.throttle_pwm_us) > 5.0


def test_stop_lets_go_at_rest() -> None:
    ctrl = MotionController(CP, VEHICLE)
    for _ in range(50):
        ctrl.update(inp(0.3, 0.2, 0.25, 0.1), DT)
    braking = ctrl.update(inp(0.0, 0.0, 0.2, 0.0, Manoeuvre.STOP), DT)
    assert not braking.released and braking.throttle_pwm_us < CP.mixer.neutral_pwm_us + 1e-9
    rest = ctrl.update(inp(0.0, 0.0, 0.0, 0.0, Manoeuvre.STOP), DT)
    assert rest.released
    assert rest.throttle_pwm_us == rest.steering_pwm_us == CP.mixer.neutral_pwm_us
    assert rest.torques.left_nm == rest.torques.right_nm == 0.0
    assert ctrl.state.speed.integrator == 0.0 and ctrl.state.yaw_rate.integrator == 0.0


def test_full_scale_torque_beyond_the_motors_is_refused() -> None:
    bad = dataclasses.replace(
        CP, mixer=dataclasses.replace(CP.mixer, full_scale_wheel_torque_nm=80.0)
    )
    with pytest.raises(ParamError, match="full_scale_wheel_torque_nm"):
        MotionController(bad, VEHICLE)


def test_non_finite_inputs_are_named() -> None:
    ctrl = MotionController(CP, VEHICLE)
    with pytest.raises(ValueError, match="yaw_rate_radps"):
        ctrl.update(inp(0.3, 0.0, 0.3, float("nan")), DT)


def test_speed_integrator_does_not_wind_while_steering_takes_the_mixer() -> None:
    # A pivot's full steering leaves the throttle no share (steering wins): the speed loop
    # must not integrate the error it cannot act on, or it overshoots once the turn lets go.
    assert CP.mixer.steering_priority == 1.0
    ctrl = MotionController(NO_RAMP, VEHICLE)
    half = CP.mixer.half_range_pwm_us
    integral_at_full: float | None = None
    for _ in range(250):  # 5 s: the rover cannot turn (measured 0) nor move
        out = ctrl.update(inp(0.5, 1.5, 0.0, 0.0), DT)
        if out.steering_pwm_us == CP.mixer.neutral_pwm_us + half:  # past the steering slew
            assert out.throttle_pwm_us == CP.mixer.neutral_pwm_us and out.throttle_limited
            if integral_at_full is None:
                integral_at_full = ctrl.state.speed.integrator
    assert integral_at_full is not None
    assert ctrl.state.speed.integrator <= integral_at_full  # 4.8 s of error, not integrated
    assert ctrl.state.speed.integrator < 0.05 * NO_RAMP.speed.integrator_limit_us


def test_speed_setpoint_ramps_at_the_acceleration_limit() -> None:
    a = CP.limits.accel_mps2
    assert a > 0.0
    ctrl = MotionController(CP, VEHICLE)
    measured = 0.0
    for k in range(1, 80):
        out = ctrl.update(inp(0.5, 0.0, measured, 0.0), DT)
        assert out.speed_cmd_mps == pytest.approx(min(0.5, a * k * DT), abs=1e-12)
        measured = out.speed_cmd_mps  # a rover that keeps up with its ramp
    # a fresh controller taking over a rolling rover starts from its speed: no step down
    fresh = MotionController(CP, VEHICLE).update(inp(0.5, 0.0, 0.45, 0.0), DT)
    assert fresh.speed_cmd_mps == pytest.approx(0.45 + a * DT)
    # a stop is not delayed by the ramp when decel_mps2 = 0
    assert CP.limits.decel_mps2 == 0.0
    assert ctrl.update(inp(0.0, 0.0, 0.5, 0.0), DT).speed_cmd_mps == 0.0


def test_speed_setpoint_never_leads_the_rover_by_more_than_the_bound() -> None:
    lead = CP.limits.speed_lead_mps
    assert 0.0 < lead < 0.5 - 0.2
    ctrl = MotionController(CP, VEHICLE)
    for _ in range(100):  # a rover held at 0.2 m/s (the turn-in takes its thrust)
        out = ctrl.update(inp(0.5, 0.0, 0.2, 0.0), DT)
        assert out.speed_cmd_mps <= 0.2 + lead + 1e-12
    assert out.speed_cmd_mps == pytest.approx(0.2 + lead)
    # rolling backwards counts as at rest: the bound does not pull the setpoint below zero
    back = MotionController(CP, VEHICLE)
    for _ in range(50):
        out = back.update(inp(0.5, 0.0, -0.05, 0.0), DT)
        assert 0.0 <= out.speed_cmd_mps <= lead + 1e-12


def _drive_after_a_turn_in(params: ControlParams) -> list[float]:
    """Closed loop on a longitudinal rover: thrust from the side torques, rolling resistance,
    and for the first 2.5 s the extra drag of a turn-in after a pivot (the sliding wheels
    take most of the thrust); the effective mass includes the motors' back-EMF lag (the
    PyBullet rover answers a throttle step as a ~200 kg body). Returns the speed trace."""
    mass_kg, rolling_n, turn_drag_n = 200.0, 29.0, 120.0
    radius_m = VEHICLE.wheel.radius_m
    ctrl = MotionController(params, VEHICLE)
    v, trace = 0.0, []
    for k in range(int(12.0 / DT)):
        out = ctrl.update(inp(0.5, 0.0, v, 0.0), DT)
        thrust_n = (out.torques.left_nm + out.torques.right_nm) / radius_m
        drag_n = rolling_n * math.tanh(v / 0.01) + (turn_drag_n if k * DT < 2.5 else 0.0)
        v += (thrust_n - drag_n) / mass_kg * DT
        trace.append(v)
    return trace


def test_no_speed_overshoot_when_the_rover_lags_its_ramp() -> None:
    # The PyBullet thesis run passed 0.64 m/s after its pivot: the ramp ran ahead of a rover
    # held back by the turn-in and the error wound the speed integrator up.
    trace = _drive_after_a_turn_in(CP)
    assert max(trace) <= 0.52
    assert trace[-1] == pytest.approx(0.5, abs=0.02)  # and it still gets to the cruise speed
    # the same loop with the ramp's lead unbounded and the integrator free overshoots
    free = dataclasses.replace(CP, limits=dataclasses.replace(CP.limits, speed_lead_mps=2.0))
    assert max(_drive_after_a_turn_in(free)) > max(trace)


def test_speed_integrator_still_finds_a_real_deficit() -> None:
    # A rover that does not gain speed (a slope, soft sand) must get the integral's help,
    # even while the ramp's lead bound holds the setpoint.
    ctrl = MotionController(CP, VEHICLE)
    for _ in range(20):
        ctrl.update(inp(0.5, 0.0, 0.2, 0.0), DT)
    before = ctrl.state.speed.integrator
    for _ in range(100):
        out = ctrl.update(inp(0.5, 0.0, 0.2, 0.0), DT)
    assert ctrl.state.speed.integrator > before + 5.0
    assert out.speed_pid.i == ctrl.state.speed.integrator


def test_speed_integrator_held_while_the_rover_speeds_up_behind_the_ramp() -> None:
    ctrl = MotionController(CP, VEHICLE)
    v = 0.0
    for _ in range(100):  # accelerating at 0.1 m/s^2, a fifth of the ramp
        ctrl.update(inp(0.5, 0.0, v, 0.0), DT)
        v += 0.1 * DT
    assert v < 0.5 - CP.limits.speed_lead_mps  # the setpoint was held all along
    # only the first ticks, before the measured acceleration is known, integrate (free, the
    # lead's error would have wound it to ki * lead * 2 s = 20 us)
    assert ctrl.state.speed.integrator < 0.01 * CP.speed.move.ki_us_per_m * 0.1 * 2.0


def test_pivot_speed_integral_is_not_carried_into_the_drive() -> None:
    ctrl = MotionController(CP, VEHICLE)
    for _ in range(100):  # the pivot drifts backwards; ROTATE's speed loop integrates
        ctrl.update(inp(0.0, -0.4, -0.04, -0.4, Manoeuvre.ROTATE), DT)
    assert ctrl.state.speed.integrator > 5.0
    ctrl.update(inp(0.4, -0.4, 0.0, -0.4, Manoeuvre.MOVE), DT)
    assert abs(ctrl.state.speed.integrator) < 1.0
