"""The output predictor (companion.estimation.output): what the controllers steer by.

The filter's corrections reach the output as a first-order lag of `output.time_constant_s`,
its prediction at once, its resets at once; on a seeded noisy GPS stream the output moves in
ramps where the filter steps, without straying from the truth further than the filter does.
The `ekf` state source hands the runtime the output, and the GCS the filter's own state.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_estimation_source import ARDUROVER_AUTO, Stand, _telemetry
from test_estimation_support import GPS_EVERY, HOME, RATE_HZ, Rover, params

from companion.estimation import EstimationParams, Estimator, EstimatorStatus
from companion.estimation.output import OutputState, output_start, output_step
from companion.estimation.params import OutputParams
from companion.params import defaults
from companion.runtime.ekf_source import EkfSource

DT_S = 1.0 / RATE_HZ
TAU = OutputParams(time_constant_s=0.5)


def _status() -> EstimatorStatus:
    """An aligned filter's status, standing at the origin."""
    rover = Rover(Estimator(params(), HOME))
    rover.run(1.0)
    return rover.est.status()


def _moved(
    s: EstimatorStatus,
    dt_s: float,
    north_m: float = 0.0,
    yaw_rad: float = 0.0,
    correction_north_m: float = 0.0,
    correction_yaw_rad: float = 0.0,
) -> EstimatorStatus:
    c = s.corrections
    return dataclasses.replace(
        s,
        t_s=s.t_s + dt_s,
        north_m=s.north_m + north_m,
        yaw_rad=math.remainder(s.yaw_rad + yaw_rad, 2.0 * math.pi),
        corrections=(c[0] + correction_north_m, c[1], c[2] + correction_yaw_rad),
    )


def test_a_correction_reaches_the_output_as_a_first_order_lag() -> None:
    s = _status()
    state = output_start(s)
    s = _moved(s, DT_S, north_m=1.0, correction_north_m=1.0)  # a fix moved the filter 1 m
    state, out = output_step(state, s, TAU)
    assert out.north_m - (s.north_m - 1.0) == pytest.approx(1.0 - math.exp(-DT_S / 0.5))
    assert out.speed_mps == s.speed_mps  # the speed is the filter's (its corrections: a stream)
    for _ in range(round(0.5 / DT_S) - 1):  # one time constant in all
        s = _moved(s, DT_S)
        state, out = output_step(state, s, TAU)
    assert s.north_m - out.north_m == pytest.approx(math.exp(-1.0), abs=1e-9)
    assert out.lag_m == pytest.approx(math.exp(-1.0), abs=1e-9)
    for _ in range(round(3.0 / DT_S)):
        s = _moved(s, DT_S)
        state, out = output_step(state, s, TAU)
    assert out.north_m == pytest.approx(s.north_m, abs=0.01)


def test_the_prediction_reaches_the_output_at_once() -> None:
    s = _status()
    state = output_start(s)
    for _ in range(50):  # driving north: the filter's prediction, no correction
        s = _moved(s, DT_S, north_m=0.01, yaw_rad=0.002)
        state, out = output_step(state, s, TAU)
        assert (out.north_m, out.yaw_rad) == pytest.approx((s.north_m, s.yaw_rad), abs=1e-12)


def test_no_time_constant_hands_the_filter_through() -> None:
    s = _status()
    state = output_start(s)
    s = _moved(s, DT_S, north_m=0.3, correction_north_m=0.3)
    _, out = output_step(state, s, OutputParams(time_constant_s=0.0))
    assert out.north_m == s.north_m and out.lag_m == 0.0


def test_yaw_corrections_across_pi_stay_small_and_wrapped() -> None:
    s = dataclasses.replace(_status(), yaw_rad=math.pi - 0.01)
    state = output_start(s)
    # The filter's yaw is corrected by +0.02 rad, across ±π: a small step, not a turn.
    s = _moved(s, DT_S, yaw_rad=0.02, correction_yaw_rad=0.02)
    state, out = output_step(state, s, TAU)
    assert s.yaw_rad < 0.0 < out.yaw_rad  # the output has not yet crossed
    assert math.remainder(s.yaw_rad - out.yaw_rad, 2 * math.pi) == pytest.approx(
        0.02 * math.exp(-DT_S / 0.5)
    )
    assert -math.pi < out.yaw_rad <= math.pi
    assert isinstance(state, OutputState) and abs(state.lag[2]) < 0.02


def test_a_position_reset_reaches_the_output_at_once() -> None:
    """A GPS offset held past the glitch timeout is taken as the receiver having moved on:
    the filter resets its position, and the output goes with it in the same tick."""
    rover = Rover(Estimator(params(), HOME), speed_mps=0.5)
    rover.run(5.0)
    state = output_start(rover.est.status())
    rover.gps_offset = (8.0, 0.0)
    out = None
    for _ in range(round(12.0 * RATE_HZ)):
        rover.tick()
        status = rover.est.status()
        state, out = output_step(state, status, TAU)
        if status.gps_resets:
            break
    assert status.gps_resets == 1 and out is not None
    assert status.north_m - rover.north > 7.0  # the filter jumped to the offset fixes
    assert out.lag_m < 0.05  # and so did the output


def _noisy_run(seconds: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A rover driving east at 0.5 m/s, GPS with 1.5 m white noise per axis (seeded): the
    filter's and the output's east-north positions, and the truth, per tick."""
    rng = np.random.default_rng(seed)
    rover = Rover(Estimator(params(), HOME), yaw_rad=math.pi / 2, speed_mps=0.5)
    rover.run(8.0)
    state = output_start(rover.est.status())
    raw, smooth, truth = [], [], []
    for _ in range(round(seconds * RATE_HZ)):
        if rover.k % GPS_EVERY == 0:
            rover.gps_offset = (float(rng.normal(0.0, 1.5)), float(rng.normal(0.0, 1.5)))
        rover.tick()
        status = rover.est.status()
        state, out = output_step(state, status, TAU)
        raw.append((status.north_m, status.east_m))
        smooth.append((out.north_m, out.east_m))
        truth.append((rover.north, rover.east))
    return np.array(raw), np.array(smooth), np.array(truth)


@pytest.mark.parametrize("seed", (1, 2))
def test_on_noisy_gps_the_output_ramps_where_the_filter_steps(seed: int) -> None:
    raw, smooth, truth = _noisy_run(30.0, seed)
    # Sideways (north: the rover drives east) the filter moves only by its corrections.
    raw_step = np.abs(np.diff(raw[:, 0])).max()
    smooth_step = np.abs(np.diff(smooth[:, 0])).max()
    assert raw_step > 0.005  # the fixes do step the filter
    assert smooth_step <= 0.1 * raw_step
    raw_rms = np.sqrt(np.mean(np.sum((raw - truth) ** 2, axis=1)))
    smooth_rms = np.sqrt(np.mean(np.sum((smooth - truth) ** 2, axis=1)))
    assert smooth_rms <= raw_rms + 0.01


def test_the_source_steers_by_the_output_and_tells_the_filter() -> None:
    """The `ekf` source's NavState is the output predictor's; its status (the GCS's
    NAMED_VALUE_FLOAT) the filter's own. The test rover stands with fixes scattered by 0.8 m."""
    source = EkfSource(defaults(EstimationParams), 0.1)
    stand = Stand(source, _telemetry(True, ARDUROVER_AUTO))
    navs, statuses = [], []
    for _ in range(round(8 * RATE_HZ)):
        navs.append(stand.tick())
        statuses.append(source.last_status)
    waiting = [(n, s) for n, s in zip(navs, statuses, strict=True) if s.aligned and not n.valid]
    assert waiting and all(n.north_m == s.north_m for n, s in waiting)  # set off on the filter
    steering = [(n, s) for n, s in zip(navs, statuses, strict=True) if n.valid]
    nav_n = np.array([n.north_m for n, _ in steering])
    raw_n = np.array([s.north_m for _, s in steering])
    assert np.abs(nav_n - raw_n).max() > 1e-3  # not the filter's state
    assert np.abs(nav_n - raw_n).max() < 0.1  # but close behind it
    assert np.abs(np.diff(nav_n)).max() < 0.5 * np.abs(np.diff(raw_n)).max()
