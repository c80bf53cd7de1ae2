"""The navigation EKF's models: odometry slip and scale, gyro bias, heading, bad input, order."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import pytest
from test_estimation_support import GPS_EVERY, HOME, RATE_HZ, Rover, fix, params

from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    ImuInput,
    OdometryInput,
    TickInputs,
    run_tick,
)
from companion.estimation.model import DIM_X, S
from companion.params import defaults
from companion.wire_units import G_MPS2


def test_odometry_noise_grows_with_slip() -> None:
    sigmas = {}
    for slip in (0.0, 0.3):
        est = Estimator(defaults(EstimationParams), HOME)
        rover = Rover(est, speed_mps=0.5)
        rover.slip = slip
        # 20 s: with the odometry scale's wide prior (wheels may read 15 % fast), telling the
        # scale from the speed takes GPS velocity a while.
        rover.run(20.0)
        sigmas[slip] = est.status().speed_sigma_mps
        # The slip-corrected wheel speed is the ground speed either way.
        assert est.status().speed_mps == pytest.approx(0.5, abs=0.01)
    assert sigmas[0.3] > 1.5 * sigmas[0.0]


def _scale_after_standing(est: Estimator, seconds: float, seed: int) -> tuple[float, float]:
    """Standing still with a noisy accelerometer (the speed estimate wanders by millimetres
    per second); the odometry scale state and its σ after `seconds`."""
    rng = np.random.default_rng(seed)
    accel_sigma = 0.2  # m/s², about a Cube's accelerometer noise at 50 Hz with vibration
    for k in range(round(seconds * RATE_HZ)):
        t = k / RATE_HZ
        est.fuse_attitude(AttitudeInput(t, 0.0, 0.0, 0.0))
        est.predict(ImuInput(t, (rng.normal(0.0, accel_sigma), 0.0, -G_MPS2), (0.0, 0.0, 0.0)))
        est.fuse_odometry(OdometryInput(t, 0.0, 0.0))
        if k % GPS_EVERY == 0:
            est.fuse_gps(fix(t, 0.0, 0.0))
    status = est.status()
    return status.odometry_scale_error, math.sqrt(status.covariance[S.ODO_SCALE][S.ODO_SCALE])


def test_standing_still_leaves_the_odometry_scale_alone() -> None:
    """h = v(1 + k) linearised at a small speed error moves k towards -1 at every update; the
    filter must not learn a scale from wheels that do not turn (in SITL this walked k from 0
    to -0.13 before the start, and the rover then ran 1.5 m past its goal)."""
    # An uncalibrated rover (k from 0, σ 0.15): the widest prior, the strongest pull.
    uncalibrated = {"init_odometry_scale_error": 0.0, "init_odometry_scale_sigma": 0.15}
    k, sigma = _scale_after_standing(Estimator(params(health=uncalibrated), HOME), 30.0, seed=4)
    assert abs(k) < 0.01
    assert sigma == pytest.approx(0.15, rel=0.02)
    # The same with the scale fused at any speed: the bilinear bias shows.
    naive = Estimator(params(health=uncalibrated, odometry={"scale_min_speed_mps": 0.0}), HOME)
    k_naive, _ = _scale_after_standing(naive, 30.0, seed=4)
    assert k_naive < -0.03


def test_standing_still_learns_the_gyro_bias() -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    rover = Rover(est, gyro_bias_radps=math.radians(0.3))
    rover.run(20.0)
    status = est.status()
    assert status.gyro_bias_radps == pytest.approx(math.radians(0.3), rel=0.05)
    assert status.yaw_rad == pytest.approx(0.0, abs=math.radians(0.5))


def test_heading_residual_wraps_across_pi() -> None:
    est = Estimator(params(heading={"use": "fuse"}), HOME)
    rover = Rover(est, yaw_rad=math.pi - 0.01)
    rover.run(1.0)
    rover.yaw = -math.pi + 0.01  # 0.02 rad clockwise, across the ±π seam
    rover.run(1.0)
    status = est.status()
    inn = {i.source: i for i in status.innovations}["heading"]
    assert inn.accepted and abs(inn.innovation[0]) < 0.03
    assert abs(abs(status.yaw_rad) - math.pi) < 0.03


def test_bad_inputs_are_dropped_without_losing_the_state(caplog: pytest.LogCaptureFixture) -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    rover = Rover(est)
    rover.run(3.0)
    before = est.status()
    with caplog.at_level(logging.WARNING):
        est.predict(ImuInput(1.0, (0.0, 0.0, -G_MPS2), (0.0, 0.0, 0.0)))  # from the past
    assert "older than the last" in caplog.text
    est.fuse_gps(fix(before.t_s, 50.0, 50.0, satellites=3))  # too few satellites: unused
    est.fuse_gps(fix(before.t_s, 50.0, 50.0, h_acc_m=30.0))  # too inaccurate: unused
    after = est.status()
    assert (after.north_m, after.east_m) == (before.north_m, before.east_m)
    assert np.array(after.covariance).shape == (DIM_X, DIM_X)


def test_named_values_fit_mavlink_names() -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    Rover(est, speed_mps=0.3).run(2.0)
    values = est.status().named_values()
    assert {"EST_N", "EST_E", "EST_YAW", "EST_HSIG", "EST_OK", "GPS_TR", "ODO_TR"} <= set(values)
    assert all(len(name) <= 10 for name in values)  # NAMED_VALUE_FLOAT.name is char[10]
    assert all(math.isfinite(v) for v in values.values())


def test_a_tick_gives_the_same_answer_whatever_order_its_messages_were_read() -> None:
    rng = np.random.default_rng(5)
    results = []
    for shuffle in (False, True):
        est = Estimator(defaults(EstimationParams), HOME)
        for k in range(250):
            t = k / RATE_HZ
            imu = [ImuInput(t + j / 200.0, (0.1, 0.0, -G_MPS2), (0.0, 0.0, 0.01)) for j in range(4)]
            tick = TickInputs(
                imu=imu,
                attitude=[AttitudeInput(t, 0.0, 0.0, 0.3)],
                gps=[fix(t + 0.01, 0.02 * k, 0.0)] if k % GPS_EVERY == 0 else [],
                odometry=[OdometryInput(t + 0.015, 0.1, 0.1)],
            )
            if shuffle:
                tick = TickInputs(
                    imu=list(rng.permutation(np.array(imu, dtype=object))),
                    attitude=tick.attitude,
                    gps=tick.gps,
                    odometry=tick.odometry,
                )
            status = run_tick(est, tick)
        results.append(status)
    assert results[0] == results[1]
    assert results[0].aligned


def test_autopilot_heading_is_fused_at_most_every_interval() -> None:
    p = params(heading={"use": "fuse", "interval_s": 0.2})
    est = Estimator(p, HOME)
    rover = Rover(est)
    fused_at = []
    for _ in range(3 * round(RATE_HZ)):
        rover.tick()
        inn = {i.source: i for i in est.status().innovations}.get("heading")
        if inn is not None and (not fused_at or inn.t_s != fused_at[-1]):
            fused_at.append(inn.t_s)
    gaps = np.diff(fused_at)
    assert len(fused_at) >= 13 and gaps.min() >= 0.2 - 1e-9 and gaps.max() <= 0.2 + 0.03


def test_a_steady_heading_offset_goes_into_its_state_not_into_the_yaw() -> None:
    """The autopilot's yaw reads 3 deg off: driving straight north with GPS, the filter learns
    the offset as the autopilot's error and keeps its own yaw on the GPS course."""
    est = Estimator(params(heading={"use": "fuse"}), HOME)
    rover = Rover(est, speed_mps=0.5)
    offset = math.radians(3.0)
    real_fuse = est.fuse_attitude
    est.fuse_attitude = lambda att: real_fuse(  # type: ignore[method-assign]
        dataclasses.replace(att, yaw_rad=att.yaw_rad + offset)
    )
    rover.run(120.0)
    status = est.status()
    assert abs(status.yaw_rad) < math.radians(1.0)
    assert status.heading_bias_rad == pytest.approx(offset, abs=math.radians(1.0))


def test_sideways_slide_noise_grows_with_the_yaw_rate() -> None:
    from companion.estimation.model import lateral_noise

    p = defaults(EstimationParams)
    straight, turning = lateral_noise(p, 0.0), lateral_noise(p, 0.5)
    assert straight == p.process.lateral_speed_noise
    assert turning == pytest.approx(straight + 0.5 * p.process.lateral_turn_noise)
