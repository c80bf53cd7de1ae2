"""Leg Jacobians and the wheel-load estimate against closed forms (SPEC eq. 3.12 and beyond)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_suspension_poses import level_legs, nominal_legs

from companion.frames import Euler, rotation_from_euler
from companion.geometry import Wheel, wheel_centre_frd_m
from companion.params import defaults, load_vehicle
from companion.params.vehicle import VehicleParams
from companion.suspension.kinematics import (
    LegState,
    contact_point_frd_m,
    gravity_torques_nm,
    ground_plane,
    leg_jacobians,
    total_com_frd_m,
)
from companion.suspension.loads import LoadInputs, estimate_loads, geometric_loads
from companion.suspension.params import LoadParams
from companion.wire_units import G_MPS2

VEHICLE = load_vehicle()
WEIGHT_N = VEHICLE.total_mass_kg * G_MPS2


def _com_x(vehicle: VehicleParams, legs: dict[Wheel, LegState]) -> float:
    jacs = {w: leg_jacobians(vehicle, w, legs[w]) for w in Wheel}
    return float(total_com_frd_m(vehicle, jacs)[0])


def test_joint_jacobians_match_finite_differences_of_the_shared_geometry() -> None:
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(20):
        for w in Wheel:
            alpha = rng.uniform(VEHICLE.leg.alpha_min_rad, VEHICLE.leg.alpha_max_rad)
            beta = rng.uniform(0.0, math.radians(110.0))
            jac = leg_jacobians(VEHICLE, w, LegState(alpha, beta))
            c = np.array(wheel_centre_frd_m(VEHICLE, w, alpha, beta))
            d_alpha = (np.array(wheel_centre_frd_m(VEHICLE, w, alpha + h, beta)) - c) / h
            d_beta = (np.array(wheel_centre_frd_m(VEHICLE, w, alpha, beta + h)) - c) / h
            np.testing.assert_allclose(jac.d_dalpha(c), d_alpha, atol=1e-5)
            np.testing.assert_allclose(jac.d_dbeta(c), d_beta, atol=1e-5)


def test_ground_plane_and_ride_height_at_the_nominal_pose() -> None:
    legs = nominal_legs(VEHICLE)
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    plane = ground_plane(VEHICLE, jacs)
    leg = VEHICLE.leg
    drop = wheel_centre_frd_m(
        VEHICLE, Wheel.FRONT_LEFT, leg.alpha_nominal_rad, leg.beta_nominal_rad
    )[2]
    np.testing.assert_allclose(plane.normal_frd, [0.0, 0.0, -1.0], atol=1e-12)
    assert plane.ride_height_m == pytest.approx(drop + VEHICLE.wheel.radius_m, abs=1e-12)


def test_ground_plane_of_a_chassis_pitched_against_flat_ground() -> None:
    # Front wheels 4 cm further down than the rear: the chassis is nose-up on the ground.
    legs = {}
    for w in Wheel:
        drop = 0.35 if w.is_front else 0.31
        legs.update(level_legs(VEHICLE, {w: math.radians(65.0)}, drop))
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    plane = ground_plane(VEHICLE, jacs)
    x_front = jacs[Wheel.FRONT_LEFT].centre_m[0]
    x_rear = jacs[Wheel.REAR_LEFT].centre_m[0]
    tilt = math.atan2(0.04, x_front - x_rear)
    # Ground normal leans forward in the body frame by the chassis' nose-up angle.
    np.testing.assert_allclose(plane.normal_frd, [math.sin(tilt), 0.0, -math.cos(tilt)], atol=1e-12)


def test_level_ground_symmetric_pose_is_thesis_eq_3_12() -> None:
    legs = nominal_legs(VEHICLE)
    est = geometric_loads(VEHICLE, legs, Euler(0.0, 0.0, 0.0))
    com_x = _com_x(VEHICLE, legs)
    x_front = wheel_centre_frd_m(
        VEHICLE, Wheel.FRONT_LEFT, legs[Wheel.FRONT_LEFT].alpha_rad, legs[Wheel.FRONT_LEFT].beta_rad
    )[0]
    b = x_front - com_x
    a = x_front + com_x  # rear wheel at -x_front
    n = est.normal_load_n
    # N1 a = N2 b, N4 a = N3 b, ΣN = m g (thesis eq. 3.12), and left = right.
    assert n[Wheel.REAR_LEFT] * a == pytest.approx(n[Wheel.FRONT_LEFT] * b, rel=1e-9)
    assert n[Wheel.REAR_RIGHT] * a == pytest.approx(n[Wheel.FRONT_RIGHT] * b, rel=1e-9)
    assert sum(n.values()) == pytest.approx(WEIGHT_N, rel=1e-9)
    assert n[Wheel.FRONT_LEFT] == pytest.approx(WEIGHT_N * a / (2 * (a + b)), rel=1e-9)
    for w in Wheel:
        assert est.longitudinal_force_n[w] == pytest.approx(0.0, abs=1e-9)


def test_unequal_semi_wheelbases_on_level_ground() -> None:
    alphas = {
        Wheel.REAR_LEFT: math.radians(60.0),
        Wheel.FRONT_LEFT: math.radians(72.0),
        Wheel.FRONT_RIGHT: math.radians(66.0),
        Wheel.REAR_RIGHT: math.radians(74.0),
    }
    legs = level_legs(VEHICLE, alphas, 0.30)
    est = geometric_loads(VEHICLE, legs, Euler(0.0, 0.0, 0.0))
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    com = total_com_frd_m(VEHICLE, jacs)
    e = {w: jacs[w].centre_m[0] - com[0] for w in Wheel}
    y = {w: jacs[w].centre_m[1] - com[1] for w in Wheel}
    assert len({round(v, 6) for v in e.values()}) == 4  # four different semi-wheelbases
    # Equal compliance on a rigid chassis: loads affine in the contact position, with
    # Σ N = m g, Σ N e = 0, Σ N y = 0 (force, pitch and roll balance).
    design = np.array([[1.0, e[w], y[w]] for w in Wheel])
    lam = np.linalg.solve(design.T @ design, np.array([WEIGHT_N, 0.0, 0.0]))
    expected = design @ lam
    got = np.array([est.normal_load_n[w] for w in Wheel])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert sum(got * np.array([e[w] for w in Wheel])) == pytest.approx(0.0, abs=1e-9)


def test_slope_shifts_load_downhill_by_the_closed_form() -> None:
    slope = math.radians(10.0)  # climbing, nose up, chassis parallel to the ground
    legs = nominal_legs(VEHICLE)
    est = geometric_loads(VEHICLE, legs, Euler(0.0, slope, 0.0))
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    com = total_com_frd_m(VEHICLE, jacs)
    normal = np.array([0.0, 0.0, -1.0])
    p_front = contact_point_frd_m(VEHICLE, jacs[Wheel.FRONT_LEFT], normal) - com
    p_rear = contact_point_frd_m(VEHICLE, jacs[Wheel.REAR_LEFT], normal) - com
    h = p_front[2]  # CoM height above the contacts
    b, a = p_front[0], -p_rear[0]
    # 2 N_f + 2 N_r = m g cos θ;  2 (N_f b − N_r a) = −h m g sin θ (the slope's traction
    # force acts at the contacts, h below the CoM).
    w_n = WEIGHT_N * math.cos(slope)
    w_t = WEIGHT_N * math.sin(slope)
    n_front = (w_n * a - h * w_t) / (2 * (a + b))
    n_rear = (w_n * b + h * w_t) / (2 * (a + b))
    assert est.normal_load_n[Wheel.FRONT_LEFT] == pytest.approx(n_front, rel=1e-9)
    assert est.normal_load_n[Wheel.REAR_RIGHT] == pytest.approx(n_rear, rel=1e-9)
    # The tangential forces hold the rover on the slope: m g sin θ up the slope in all.
    assert sum(est.longitudinal_force_n.values()) == pytest.approx(w_t, rel=1e-9)


def test_tilted_chassis_on_level_ground_loads_follow_the_world_geometry() -> None:
    # Rear wheels lowered: the chassis leans back on level ground; gravity stays along the
    # ground normal, so the loads depend on where the contacts are seen from above.
    legs = {}
    for w in Wheel:
        drop = 0.30 if w.is_front else 0.34
        legs.update(level_legs(VEHICLE, {w: math.radians(66.0)}, drop))
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    plane = ground_plane(VEHICLE, jacs)
    tilt = math.asin(plane.normal_frd[0])  # normal leans back: the chassis is nose-down
    attitude = Euler(0.0, tilt, 0.0)  # so that the ground is level in the world
    r = rotation_from_euler(attitude)
    np.testing.assert_allclose(r @ plane.normal_frd, [0.0, 0.0, -1.0], atol=1e-12)
    est = geometric_loads(VEHICLE, legs, attitude)
    com = total_com_frd_m(VEHICLE, jacs)
    horiz = {
        w: (r @ (contact_point_frd_m(VEHICLE, jacs[w], plane.normal_frd) - com))[:2] for w in Wheel
    }
    design = np.array([[1.0, horiz[w][0], horiz[w][1]] for w in Wheel])
    expected = design @ np.linalg.solve(design.T @ design, np.array([WEIGHT_N, 0.0, 0.0]))
    got = np.array([est.normal_load_n[w] for w in Wheel])
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_hip_torques_reveal_a_warp_the_geometry_cannot_see() -> None:
    legs = nominal_legs(VEHICLE)
    static = geometric_loads(VEHICLE, legs, Euler(0.0, 0.0, 0.0))
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    normal = np.array([0.0, 0.0, -1.0])
    gravity = np.array([0.0, 0.0, G_MPS2])
    warp = {
        Wheel.REAR_LEFT: 30.0,
        Wheel.FRONT_RIGHT: 30.0,
        Wheel.FRONT_LEFT: -30.0,
        Wheel.REAR_RIGHT: -30.0,
    }
    true_n = {w: static.normal_load_n[w] * 1.0 for w in Wheel}
    # A diagonal exchange changes neither the total nor the pitch and roll moments when the
    # semi-wheelbases are equal side to side, but it is a load ratio of 1.7 across a diagonal.
    lever_sum = sum(warp[w] * jacs[w].centre_m[0] for w in Wheel)
    assert abs(lever_sum) < 1e-9
    hip = {}
    for w in Wheel:
        true_n[w] += warp[w]
        p = contact_point_frd_m(VEHICLE, jacs[w], normal)
        hip_g, _ = gravity_torques_nm(VEHICLE, jacs[w], gravity)
        # Hip statics, written out: τ + J_α·f + w_s = 0 with f = N·n (no drive force).
        hip[w] = -float(jacs[w].d_dalpha(p) @ (true_n[w] * normal)) - hip_g
    # A well-known gearbox (3 N m): the rows outweigh the even-share prior.
    params = dataclasses.replace(defaults(LoadParams), use_knee_springs=False, hip_sigma_nm=3.0)
    est = estimate_loads(
        VEHICLE,
        params,
        LoadInputs(
            legs=legs,
            attitude=Euler(0.0, 0.0, 0.0),
            hip_torque_nm=hip,
            wheel_torque_nm={w: 0.0 for w in Wheel},
        ),
    )
    for w in Wheel:
        assert est.normal_load_n[w] == pytest.approx(true_n[w], rel=0.05)
        assert abs(static.normal_load_n[w] - true_n[w]) > 25.0
    assert est.measurement_rows == 8


def test_knee_readings_at_an_end_stop_are_not_used() -> None:
    legs = {w: LegState(math.radians(70.0), VEHICLE.end_stop.beta_max_rad) for w in Wheel}
    params = dataclasses.replace(defaults(LoadParams), use_hip_torques=False)
    est = estimate_loads(VEHICLE, params, LoadInputs(legs=legs, attitude=Euler(0.0, 0.0, 0.0)))
    assert est.measurement_rows == 0
    legs = nominal_legs(VEHICLE)
    est = estimate_loads(VEHICLE, params, LoadInputs(legs=legs, attitude=Euler(0.0, 0.0, 0.0)))
    assert est.measurement_rows == 4
    assert sum(est.normal_load_n.values()) == pytest.approx(WEIGHT_N, rel=1e-9)


def test_accelerometer_braking_moves_load_forward() -> None:
    legs = nominal_legs(VEHICLE)
    params = dataclasses.replace(
        defaults(LoadParams), use_knee_springs=False, use_accelerometer=True
    )
    at_rest = estimate_loads(VEHICLE, params, LoadInputs(legs, Euler(0.0, 0.0, 0.0)))
    braking = estimate_loads(
        VEHICLE,
        params,
        LoadInputs(legs, Euler(0.0, 0.0, 0.0), specific_force_frd_mps2=(-2.0, 0.0, -G_MPS2)),
    )
    gain = braking.normal_load_n[Wheel.FRONT_LEFT] - at_rest.normal_load_n[Wheel.FRONT_LEFT]
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    com = total_com_frd_m(VEHICLE, jacs)
    p_front = contact_point_frd_m(VEHICLE, jacs[Wheel.FRONT_LEFT], np.array([0.0, 0.0, -1.0]))
    p_rear = contact_point_frd_m(VEHICLE, jacs[Wheel.REAR_LEFT], np.array([0.0, 0.0, -1.0]))
    h = (p_front - com)[2]
    wheelbase = p_front[0] - p_rear[0]
    # Load transfer m·a·h / L, shared by the two front wheels.
    assert gain == pytest.approx(VEHICLE.total_mass_kg * 2.0 * h / wheelbase / 2, rel=1e-6)


def test_a_wheel_torque_past_the_grip_tells_no_more_than_the_grip() -> None:
    # A pivot's start asks the diagonal traction favours several times what its loads can
    # transmit: the wheel spins up, the contact pushes with about μ N. The estimate must not
    # read the excess as load (traction would then load those wheels more, and so on).
    legs = nominal_legs(VEHICLE)
    params = defaults(LoadParams)
    static = geometric_loads(VEHICLE, legs, Euler(0.0, 0.0, 0.0))
    grip_nm = {
        w: params.friction_coefficient * static.normal_load_n[w] * VEHICLE.wheel.radius_m
        for w in Wheel
    }

    def loads(scale: float) -> np.ndarray:
        torque = {w: scale * grip_nm[w] * (1.0 if w.is_left else -1.0) for w in Wheel}
        inputs = LoadInputs(legs=legs, attitude=Euler(0.0, 0.0, 0.0), wheel_torque_nm=torque)
        est = estimate_loads(VEHICLE, params, inputs)
        return np.array([est.normal_load_n[w] for w in Wheel])

    at_grip, far_past = loads(1.0), loads(4.0)
    np.testing.assert_allclose(far_past, at_grip, atol=1e-9)
    # Within the grip the torque is a measurement: a tenth of it is not the same as all of it
    # (from half the grip on, one wheel of the diagonal is already estimated off the ground).
    assert np.max(np.abs(loads(0.1) - at_grip)) > 5.0
    # Whatever the torques say, no wheel pulls on the ground and the weight is carried.
    for scale in (0.1, 0.5, 1.0, 4.0):
        assert np.all(loads(scale) >= 0.0)
        assert float(np.sum(loads(scale))) == pytest.approx(float(np.sum(at_grip)), rel=1e-9)
