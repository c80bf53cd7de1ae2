"""The navigation EKF: alignment, filterpy's update, gating, glitches, outages, delay, biases."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import pytest
from filterpy.kalman import update as kf_update

from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    GpsInput,
    GpsState,
    ImuInput,
    OdometryInput,
    TickInputs,
    run_tick,
)
from companion.estimation.model import DIM_X, S, gps_position_jacobian
from companion.frames import GeoPoint, geodetic_from_ned
from companion.params import ParamError, defaults, load_named
from companion.wire_units import G_MPS2

HOME = GeoPoint(44.4949, 11.3426, 54.0)
RATE_HZ = 50.0
GPS_EVERY = 10  # 5 Hz
ACCEL_MPS2 = 0.5


def params(**sections: dict[str, object]) -> EstimationParams:
    base = defaults(EstimationParams)
    changes = {
        name: dataclasses.replace(getattr(base, name), **values)
        for name, values in sections.items()
    }
    return dataclasses.replace(base, **changes)


def fix(t_s: float, north_m: float, east_m: float, **kw: object) -> GpsInput:
    p = geodetic_from_ned(north_m, east_m, 0.0, HOME)
    fields: dict[str, object] = {
        "fix_type": 3,
        "satellites": 12,
        "hdop": 0.9,
        "vel_ned_mps": (0.0, 0.0, 0.0),
        "h_acc_m": 1.0,
        "vel_acc_mps": 0.1,
    }
    fields.update(kw)
    return GpsInput(t_s, p.lat_deg, p.lon_deg, p.alt_m, **fields)  # type: ignore[arg-type]


class Rover:
    """Drives an estimator with ideal inputs of a rover going straight, speeding up from rest
    to `speed_mps` at `ACCEL_MPS2` (the IMU feels it)."""

    def __init__(
        self,
        est: Estimator,
        yaw_rad: float = 0.0,
        speed_mps: float = 0.0,
        gyro_bias_radps: float = 0.0,
    ) -> None:
        self.est, self.yaw, self.bias = est, yaw_rad, gyro_bias_radps
        self.target_speed, self.speed = speed_mps, 0.0
        self.north = self.east = 0.0
        self.k = 0
        self.gps_offset = (0.0, 0.0)
        self.gps_on = True
        self.gps_delay_s = 0.0
        self.slip = 0.0
        self.past: list[tuple[float, float, float]] = []

    def tick(self) -> None:
        t = self.k / RATE_HZ
        dt = 1.0 / RATE_HZ
        accel = 0.0
        if self.k:
            accel = min(ACCEL_MPS2, (self.target_speed - self.speed) / dt)
            mean_speed = self.speed + 0.5 * accel * dt
            self.speed += accel * dt
            self.north += mean_speed * math.cos(self.yaw) * dt
            self.east += mean_speed * math.sin(self.yaw) * dt
        self.past.append((t, self.north, self.east))
        self.est.fuse_attitude(AttitudeInput(t, 0.0, 0.0, self.yaw))
        self.est.predict(ImuInput(t, (accel, 0.0, -G_MPS2), (0.0, 0.0, self.bias)))
        wheel = self.speed / (1.0 - self.slip) if self.speed else 0.0
        self.est.fuse_odometry(OdometryInput(t, wheel, wheel, self.slip if self.speed else 0.0))
        if self.k % GPS_EVERY == 0 and self.gps_on:
            # The fix describes where the rover was gps_delay_s ago.
            t_then = t - self.gps_delay_s
            _, n, e = min(self.past, key=lambda p: abs(p[0] - t_then))
            vel = (self.speed * math.cos(self.yaw), self.speed * math.sin(self.yaw), 0.0)
            self.est.fuse_gps(
                fix(t, n + self.gps_offset[0], e + self.gps_offset[1], vel_ned_mps=vel)
            )
        self.k += 1

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds * RATE_HZ)):
            self.tick()

    def error_m(self) -> float:
        s = self.est.status()
        return math.hypot(s.north_m - self.north, s.east_m - self.east)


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
    moving = Estimator(defaults(EstimationParams), HOME)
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
    prior = defaults(EstimationParams).health.init_odometry_scale_sigma
    k, sigma = _scale_after_standing(Estimator(defaults(EstimationParams), HOME), 30.0, seed=4)
    assert abs(k) < 0.01
    assert sigma == pytest.approx(prior, rel=0.02)
    # The same with the scale fused at any speed: the bilinear bias shows.
    naive = Estimator(params(odometry={"scale_min_speed_mps": 0.0}), HOME)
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
