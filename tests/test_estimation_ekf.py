"""The navigation EKF: alignment, filterpy's update, gating, glitches, outages, delay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import update as kf_update
from test_estimation_support import GPS_EVERY, HOME, RATE_HZ, Rover, fix, params

from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    GpsState,
)
from companion.estimation.model import DIM_X, S, gps_position_jacobian
from companion.params import ParamError, defaults, load_named


def test_params_file_is_the_schema_defaults() -> None:
    assert load_named("tuning/estimation.yaml", EstimationParams) == defaults(EstimationParams)


def test_glitch_timeout_must_outlast_the_lost_timeout() -> None:
    with pytest.raises(ParamError, match="glitch_timeout_s"):
        params(gps={"glitch_timeout_s": 1.0, "lost_timeout_s": 2.0})


def test_waits_for_fix_and_attitude_then_aligns_on_them() -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    est.fuse_gps(fix(0.0, 3.0, -4.0))
    status = est.status()
    assert not status.aligned and not status.position_ok
    assert status.gps_state is GpsState.WAITING and "waiting" in status.reason
    est.fuse_attitude(AttitudeInput(0.1, 0.0, 0.0, 1.0))
    est.fuse_gps(fix(0.2, 0.0, 0.0, fix_type=1))  # no fix: still waiting
    assert not est.status().aligned
    est.fuse_gps(fix(0.4, 3.0, -4.0))
    status = est.status()
    assert status.aligned and status.position_ok
    assert (status.north_m, status.east_m, status.yaw_rad) == pytest.approx((3.0, -4.0, 1.0))
    # The position inherits the fix's noise and the receiver's drift: h_acc covers both.
    assert status.covariance[S.NORTH][S.NORTH] == pytest.approx(1.0**2)
    assert not status.ready_to_start  # one fix is not enough to start a mission on


def test_ready_to_start_once_standing_still_has_averaged_the_fixes() -> None:
    p = defaults(EstimationParams)
    est = Estimator(p, HOME)
    rover = Rover(est)
    ready_at = None
    while ready_at is None and rover.k < 60 * RATE_HZ:
        rover.tick()
        if est.status().ready_to_start:
            ready_at = rover.k / RATE_HZ
    assert ready_at is not None and 1.0 < ready_at < 30.0
    assert est.status().horizontal_sigma_m <= p.health.start_horizontal_sigma_m
    assert est.status().named_values()["EST_RDY"] == 1.0


def test_gps_update_is_the_kalman_update_of_the_delayed_state() -> None:
    """The estimator's fused fix equals filterpy's own linear KF update on the same prior."""
    est_params = params(gps={"delay_s": 0.0})
    est = Estimator(est_params, HOME)
    rover = Rover(est)
    rover.run(2.0)  # standing still: the history holds the current state
    prior = est.status()
    x0 = np.zeros(DIM_X)
    x0[S.NORTH], x0[S.EAST], x0[S.YAW] = prior.north_m, prior.east_m, prior.yaw_rad
    x0[S.SPEED], x0[S.GYRO_BIAS] = prior.speed_mps, prior.gyro_bias_radps
    x0[S.ACCEL_BIAS], x0[S.ODO_SCALE] = prior.accel_bias_mps2, prior.odometry_scale_error
    x0[S.GPS_BIAS_N], x0[S.GPS_BIAS_E] = prior.gps_bias_north_m, prior.gps_bias_east_m
    x0[S.HEADING_BIAS] = prior.heading_bias_rad
    P0 = np.array(prior.covariance)
    z = np.array([0.8, -0.6])
    R = np.eye(2) * (1.0**2 - est_params.gps.bias_sigma_m**2)  # h_acc 1 m, less the drift
    est.fuse_gps(fix(prior.t_s, 0.8, -0.6, vel_ned_mps=None))
    x_ref, P_ref = kf_update(x0, P0, z, R, gps_position_jacobian(x0))
    post = est.status()
    assert post.north_m == pytest.approx(float(x_ref[S.NORTH]), abs=1e-9)
    assert post.east_m == pytest.approx(float(x_ref[S.EAST]), abs=1e-9)
    assert np.array(post.covariance) == pytest.approx(P_ref, abs=1e-12)


def test_isolated_outlier_is_rejected_by_the_gate() -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    rover = Rover(est)
    rover.run(5.0)
    before = est.status()
    est.fuse_gps(fix(before.t_s, 20.0, 0.0))
    after = est.status()
    inn = {i.source: i for i in after.innovations}["gps_pos"]
    assert not inn.accepted and inn.test_ratio > 1.0
    assert inn.innovation[0] == pytest.approx(20.0, abs=1.5)
    assert (after.north_m, after.east_m) == (before.north_m, before.east_m)
    assert after.gps_state is GpsState.REJECTING
    assert after.named_values()["GPS_TR"] == pytest.approx(inn.test_ratio)


def test_short_glitch_is_ridden_out_and_persistent_offset_accepted_after_timeout() -> None:
    p = defaults(EstimationParams)
    est = Estimator(p, HOME)
    rover = Rover(est, yaw_rad=math.radians(30.0), speed_mps=0.5)
    rover.run(10.0)
    onset_s = rover.k / RATE_HZ
    rover.gps_offset = (20.0, 0.0)
    rover.run(5.0)  # a 5 s jump: rejected throughout
    assert rover.error_m() < 0.3
    assert est.status().gps_resets == 0
    sigma_before = est.status().horizontal_sigma_m
    while est.status().gps_resets == 0 and rover.k < 30 * RATE_HZ:
        rover.tick()  # the receiver has really moved on
    status = est.status()
    assert status.t_s - onset_s == pytest.approx(p.gps.glitch_timeout_s, abs=0.25)
    assert status.north_m - rover.north == pytest.approx(20.0, abs=0.5)
    # Reset onto the fix with the fix's covariance (white noise plus the receiver's drift).
    assert status.horizontal_sigma_m == pytest.approx(1.0, abs=0.05)
    assert status.horizontal_sigma_m > 2.0 * sigma_before
    rover.run(3.0)
    assert est.status().gps_state is GpsState.OK
    assert est.status().gps_resets == 1


def test_outage_dead_reckons_reports_growing_uncertainty_and_holds_above_its_bound() -> None:
    est = Estimator(
        params(health={"max_horizontal_sigma_m": 0.6, "resume_horizontal_sigma_m": 0.4}), HOME
    )
    rover = Rover(est, yaw_rad=-2.0, speed_mps=0.5)
    rover.run(30.0)
    rover.gps_on = False
    sigmas = []
    for _ in range(60):
        rover.run(1.0)
        sigmas.append(est.status().horizontal_sigma_m)
    status = est.status()
    assert status.gps_state is GpsState.LOST
    assert np.all(np.diff(sigmas) > 0.0)
    assert not status.position_ok
    assert "horizontal uncertainty" in status.reason and "lost" in status.reason
    assert rover.error_m() < 0.5  # ideal odometry: dead reckoning stays close
    rover.gps_on = True
    rover.run(5.0)
    assert est.status().position_ok and est.status().gps_state is GpsState.OK
    assert est.status().horizontal_sigma_m <= 0.4  # back under the resume bound


def test_the_hold_does_not_flicker_at_its_bound() -> None:
    """Once unfit, the position is fit again only below the resume bound (hysteresis)."""
    p = params(health={"max_horizontal_sigma_m": 0.6, "resume_horizontal_sigma_m": 0.3})
    est = Estimator(p, HOME)
    rover = Rover(est, yaw_rad=1.0, speed_mps=0.5)
    rover.run(30.0)
    rover.gps_on = False
    while est.status().position_ok:
        rover.tick()
    rover.gps_on = True
    while est.status().horizontal_sigma_m > 0.3:
        assert not est.status().position_ok
        rover.tick()
    rover.tick()
    assert est.status().position_ok


def test_offset_after_a_long_outage_is_accepted_at_once_past_the_glitch_radius() -> None:
    """Dead reckoning so uncertain that the innovation spread exceeds the glitch radius: the
    first fix back resets the position, however far it is (EKF3's GLITCH_RAD)."""
    est = Estimator(params(gps={"glitch_radius_m": 1.2, "pos_gate_sigma": 1.0}), HOME)
    rover = Rover(est, yaw_rad=0.7, speed_mps=0.5)
    rover.run(20.0)
    rover.gps_on = False
    rover.run(40.0)
    rover.gps_on, rover.gps_offset = True, (0.0, 6.0)
    back_s = rover.k / RATE_HZ
    while est.status().gps_resets == 0 and rover.k < 80 * RATE_HZ:
        rover.tick()
    status = est.status()
    assert status.gps_resets == 1
    assert status.t_s - back_s < 1.0 / RATE_HZ * GPS_EVERY + 1e-9  # the first fix back
    assert status.east_m - rover.east == pytest.approx(6.0, abs=0.5)


def test_reports_yaw_rate_and_ground_velocity() -> None:
    est = Estimator(defaults(EstimationParams), HOME)
    rover = Rover(est, yaw_rad=math.radians(60.0), speed_mps=0.4, gyro_bias_radps=0.01)
    rover.run(1.0)
    rover.speed = rover.target_speed = 0.0
    rover.run(20.0)  # standing still: learns the bias
    rover.bias = 0.01 + 0.2  # then turns at 0.2 rad/s
    rover.run(0.1)
    status = est.status()
    assert status.yaw_rate_radps == pytest.approx(0.2, abs=0.003)
    fields = status.log_fields()
    assert fields["yaw_rate_radps"] == status.yaw_rate_radps
    assert fields["p22"] == status.covariance[S.YAW][S.YAW]
    assert "odometry_test_ratio" in fields and "gps_pos_innov1" in fields
    moving = Estimator(params(), HOME)  # wheels that read true
    Rover(moving, yaw_rad=math.radians(60.0), speed_mps=0.4).run(10.0)
    vn, ve = moving.status().vel_ne_mps
    assert (vn, ve) == pytest.approx((0.2, 0.4 * math.sin(math.radians(60.0))), abs=0.01)


def test_delayed_fix_is_aligned_with_the_state_it_belongs_to() -> None:
    """At 0.5 m/s a 0.2 s old fix is 0.1 m behind: aligned, the estimate does not lag."""
    lags = {}
    for delay_s in (0.0, 0.2):
        est = Estimator(params(gps={"delay_s": delay_s}, odometry={"speed_noise_mps": 1.0}), HOME)
        rover = Rover(est, speed_mps=0.5)
        rover.gps_delay_s = 0.2
        along = []
        for _ in range(40 * round(RATE_HZ)):
            rover.tick()
            if rover.k > 10 * RATE_HZ:
                along.append(est.status().north_m - rover.north)
        lags[delay_s] = float(np.mean(along))
    assert lags[0.0] == pytest.approx(-0.1, abs=0.03)  # unaligned: lags by v·delay
    assert lags[0.2] == pytest.approx(0.0, abs=0.01)
