"""The autopilot's yaw with a compass-class error (sitl_bridge.sensors.heading), and where the
bridge reports it: ATTITUDE, ATTITUDE_QUATERNION and the headings carry it, SIM_STATE the truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from companion.frames import Euler, GeoPoint, Quaternion, euler_from_quaternion, wrap_pi
from companion.params import defaults
from companion.params.loader import replace_value
from companion.wire_units import G_MPS2
from sitl_bridge.mavlink import telemetry
from sitl_bridge.plant import PlantTruth
from sitl_bridge.sensors import GpsModel, HeadingModel, ImuModel, SensorParams

HOME = GeoPoint(50.8660, 20.6280, 260.0)


def at(t_s: float, yaw_rad: float) -> PlantTruth:
    return PlantTruth(
        t_s=t_s,
        pos_ned_m=(0.0, 0.0, 0.0),
        vel_ned_mps=(0.0, 0.0, 0.0),
        attitude=Euler(0.01, -0.02, yaw_rad),
        omega_frd_radps=(0.0, 0.0, 0.0),
        specific_force_frd_mps2=(0.0, 0.0, -G_MPS2),
        wheels={},
        legs={},
    )


def params(mode: str = "realistic", **heading: float) -> SensorParams:
    """The defaults with `heading` values in file units (`bias_sigma_deg=...`)."""
    p = dataclasses.replace(defaults(SensorParams), mode=mode)
    for key, value in heading.items():
        p = replace_value(p, f"heading.{key}", value, "test")
    return p


def test_perfect_mode_reports_the_truth() -> None:
    model = HeadingModel(params("perfect"), np.random.default_rng(3))
    for k in range(200):
        yaw = wrap_pi(0.1 * k)
        assert model.sample(at(0.02 * k, yaw)) == yaw
        assert model.error_rad == 0.0


def test_the_once_per_turn_error_follows_the_heading_with_its_amplitude() -> None:
    p = params(bias_sigma_deg=0.0, noise_deg=0.0, hard_iron_deg=2.0)
    amplitude = p.heading.hard_iron_rad
    for seed in range(5):
        model = HeadingModel(p, np.random.default_rng(seed))
        errors = []
        for k in range(360):  # a full turn on the spot
            yaw = wrap_pi(math.radians(k))
            errors.append(wrap_pi(model.sample(at(0.1 * k, yaw)) - yaw))
        e = np.array(errors)
        assert e.max() == pytest.approx(amplitude, rel=1e-3)
        assert e.min() == pytest.approx(-amplitude, rel=1e-3)
        assert abs(e.mean()) < 1e-3 * amplitude  # once per turn: no net offset over a turn
        # Standing still, it does not change: a constant offset for a rover that does not turn.
        still = [model.sample(at(40.0 + 0.1 * k, 0.5)) for k in range(50)]
        assert max(still) - min(still) < 1e-12


def test_the_slow_error_keeps_its_sigma_and_its_correlation_time() -> None:
    p = params(hard_iron_deg=0.0, noise_deg=0.0, bias_sigma_deg=2.0, bias_time_constant_s=300.0)
    sigma = p.heading.bias_sigma_rad
    rng = np.random.default_rng(11)
    runs = 2000
    start, after_tau = [], []
    for _ in range(runs):
        model = HeadingModel(p, np.random.default_rng(rng.integers(2**32)))
        start.append(model.sample(at(0.0, 0.0)))
        for k in range(1, 31):  # 10 s steps: the variance is stationary at any step
            model.sample(at(10.0 * k, 0.0))
        after_tau.append(model.error_rad)
    start_a, after_a = np.array(start), np.array(after_tau)
    # χ² bounds on 2000 samples: the sample σ lies within ±5 % of the true one at 3σ.
    assert np.std(start_a) == pytest.approx(sigma, rel=0.05)
    assert np.std(after_a) == pytest.approx(sigma, rel=0.05)
    # After one time constant the correlation is exp(-1).
    corr = float(np.corrcoef(start_a, after_a)[0, 1])
    assert corr == pytest.approx(math.exp(-1.0), abs=0.06)


def test_white_noise_has_its_sigma() -> None:
    p = params(hard_iron_deg=0.0, bias_sigma_deg=0.0, noise_deg=0.5)
    model = HeadingModel(p, np.random.default_rng(5))
    e = np.array([wrap_pi(model.sample(at(0.02 * k, 1.0)) - 1.0) for k in range(5000)])
    assert np.std(e) == pytest.approx(p.heading.noise_rad, rel=0.05)
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.05


def test_samples_out_of_time_order_are_refused() -> None:
    model = HeadingModel(params(), np.random.default_rng(1))
    model.sample(at(1.0, 0.0))
    with pytest.raises(ValueError, match=r"heading sampled at 0\.5 s after 1\.0 s"):
        model.sample(at(0.5, 0.0))


def test_attitude_carries_the_autopilot_yaw_and_sim_state_the_truth() -> None:
    p = params(bias_sigma_deg=3.0)
    rng = np.random.default_rng(2)
    truth = at(12.0, 2.0)
    imu = ImuModel(p, rng).sample(truth)
    gps = GpsModel(p, HOME, rng).sample(truth)
    heading = HeadingModel(p, rng)
    ahrs_yaw = heading.sample(truth)
    assert abs(heading.error_rad) > 1e-4
    status = telemetry.Status(3, 0, 0, 3, False, 0, 0, False, False, (1500,) * 16, None)
    snap = telemetry.Snapshot(
        t_s=truth.t_s,
        truth=truth,
        imu=imu,
        gps=gps,
        battery=telemetry.BatteryState(25.0, 1.0, 0.0, 1.0),
        home=HOME,
        unix_time_s=1.7e9,
        status=status,
        origin=HOME,
        ahrs_yaw_rad=ahrs_yaw,
    )
    att = telemetry.build("ATTITUDE", snap)
    assert att is not None
    assert att.yaw == pytest.approx(ahrs_yaw, abs=1e-6)
    assert (att.roll, att.pitch) == pytest.approx((0.01, -0.02), abs=1e-7)
    q = telemetry.build("ATTITUDE_QUATERNION", snap)
    assert q is not None

    yaw_q = euler_from_quaternion(Quaternion(q.q1, q.q2, q.q3, q.q4)).yaw_rad
    assert yaw_q == pytest.approx(ahrs_yaw, abs=1e-6)
    gpi = telemetry.build("GLOBAL_POSITION_INT", snap)
    assert gpi is not None
    assert gpi.hdg == round(math.degrees(ahrs_yaw) * 100.0) % 36000
    sim = telemetry.build("SIM_STATE", snap)
    assert sim is not None
    assert sim.yaw == pytest.approx(2.0, abs=1e-6)  # the truth, for a companion judging itself
    # Without a heading model the autopilot's yaw is the truth, as before.
    plain = dataclasses.replace(snap, ahrs_yaw_rad=None)
    plain_att = telemetry.build("ATTITUDE", plain)
    assert plain_att is not None
    assert plain_att.yaw == pytest.approx(2.0, abs=1e-6)
