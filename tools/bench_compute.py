"""Compute cost of one full companion tick, against a reference workload in the same process.

One tick is what the companion's 50 Hz loop computes between reading its inputs and writing
its commands: the estimator's tick (`companion.estimation.run_tick`: IMU prediction,
attitude, odometry and, one tick in ten, a GPS fix), the drive pipeline
(`companion.runtime.drive.DrivePipeline`: L1 guidance and manoeuvres, speed and yaw-rate
loops, skid-steer mixer, inverse motor map), the suspension core (loops, load estimate, leg
mixing) and the traction split. The inputs are the simulator's IMU and GPS models sampled
along the square route (kinematic truth), prepared before timing starts; only the cores are
timed, with `time.perf_counter` (benchmark code may read it), and with `time.process_time`
for the CPU the process spent (`tick_cpu_*`: on a shared machine a tick's wall time also
holds the time it was preempted, which its CPU time does not).

The machine is shared, so the same process also times a fixed reference workload (pure
Python float arithmetic, the kind the cores do) interleaved with the ticks, one every
`REFERENCE_EVERY_TICKS`; `tick_per_reference` (median over median) is the figure that
carries from one machine, or one load, to another. Each stage's median and 99th percentile
are reported too (`<stage>_median_us`, `<stage>_p99_us` for estimator, drive, suspension,
traction), so a change shows where it landed.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from companion.control.params import ControlParams
from companion.control.skid import SideTorques
from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    GpsInput,
    ImuInput,
    OdometryInput,
    TickInputs,
    run_tick,
)
from companion.geometry import Wheel
from companion.guidance.params import GuidanceParams
from companion.mission.goal import Goal, GoalKind
from companion.params import defaults, load_named, load_runtime, load_vehicle
from companion.params.wiring import Actuator
from companion.runtime.drive import DrivePipeline
from companion.runtime.nav import NavState
from companion.runtime.pipeline import ControlInputs
from companion.suspension import (
    LegState,
    SuspensionInputs,
    SuspensionParams,
    SuspensionSetpoint,
    SuspensionState,
)
from companion.suspension import step as suspension_step
from companion.traction import TractionInputs, TractionParams, TractionState
from companion.traction import step as traction_step
from sitl_bridge.plant import PlantTruth
from sitl_bridge.sensors.gps import GpsModel
from sitl_bridge.sensors.imu import ImuModel
from sitl_bridge.sensors.params import SensorParams
from sitl_bridge.sensors.replay import HOME
from sitl_bridge.sensors.scenarios import square_route, truth_stream

__all__ = ["reference_us", "tick_figures"]

BATTERY_V = 23.0
REFERENCE_REPEATS = 200
REFERENCE_EVERY_TICKS = 20  # interleaved, so both see the same load on a shared machine
STAGES = ("estimator", "drive", "suspension", "traction")  # in tick order


@dataclass(frozen=True)
class _TickData:
    truth: PlantTruth
    estimator: TickInputs
    feedback: dict[Actuator, MotorFeedback]


def _reference_work() -> float:
    acc = 0.0
    for i in range(2000):
        x = i * 1e-3
        acc += math.sin(x) * math.cos(x) + math.sqrt(x + 1.0)
    return acc


def _time_reference() -> float:
    t0 = time.perf_counter()
    _reference_work()
    return time.perf_counter() - t0


def reference_us() -> float:
    """Median time of a fixed pure-Python float workload (µs): the machine's yardstick."""
    return statistics.median(_time_reference() for _ in range(REFERENCE_REPEATS)) * 1e6


def _inputs(ticks: int, seed: int) -> list[_TickData]:
    vehicle = load_vehicle()
    sensors = defaults(SensorParams)
    rate_hz = load_runtime().loop.control_rate_hz
    rng = np.random.default_rng(seed)
    imu = ImuModel(sensors, np.random.default_rng(rng.integers(2**32)))
    gps = GpsModel(sensors, HOME, np.random.default_rng(rng.integers(2**32)))
    gps_every = max(1, round(rate_hz / sensors.gps.rate_hz))
    radius = vehicle.wheel.radius_m
    laps = 1 + ticks // max(1, round(150.0 * rate_hz))  # a lap of the square is ~170 s
    out: list[_TickData] = []
    for k, tr in enumerate(truth_stream(square_route() * laps, vehicle, rate_hz=rate_hz)):
        if k >= ticks:
            break
        s = imu.sample(tr)
        fixes: tuple[GpsInput, ...] = ()
        if k % gps_every == 0:
            g = gps.sample(tr)
            fixes = (
                GpsInput(
                    g.t_s,
                    g.lat_deg,
                    g.lon_deg,
                    g.alt_m,
                    int(g.fix_type),
                    g.satellites,
                    g.hdop,
                    g.vel_ned_mps,
                    g.h_acc_m,
                    g.vel_acc_mps,
                ),
            )
        a = tr.attitude
        side = {
            left: radius * sum(tr.wheels[w].spin_rate_radps for w in Wheel if w.is_left == left) / 2
            for left in (True, False)
        }
        feedback = {
            Actuator.wheel_motor(w): MotorFeedback(
                tr.t_s, 0, 0, 0.0, 0.0, tr.wheels[w].spin_rate_radps
            )
            for w in Wheel
        }
        est = TickInputs(
            (ImuInput(s.t_s, s.accel_frd_mps2, s.gyro_frd_radps),),
            (AttitudeInput(tr.t_s, a.roll_rad, a.pitch_rad, a.yaw_rad),),
            fixes,
            [OdometryInput(tr.t_s, side[True], side[False])],
        )
        out.append(_TickData(tr, est, feedback))
    return out


def tick_figures(ticks: int, seed: int = 0) -> dict[str, object]:
    vehicle = load_vehicle()
    guidance = load_named("tuning/guidance.yaml", GuidanceParams)
    control = load_named("tuning/control.yaml", ControlParams)
    susp = load_named("tuning/suspension.yaml", SuspensionParams)
    trac = load_named("tuning/traction.yaml", TractionParams)
    est_params = load_named("tuning/estimation.yaml", EstimationParams)
    dt_s = 1.0 / load_runtime().loop.control_rate_hz
    data = _inputs(ticks, seed)

    estimator = Estimator(est_params, HOME)
    drive = DrivePipeline(vehicle, lambda: guidance, lambda: control, BATTERY_V)
    s_state, t_state = SuspensionState(), TractionState()
    wheel_torque = {w: 0.0 for w in Wheel}
    goal = Goal(GoalKind.DRIVE, (200.0, 200.0), (0.0, 0.0), 0.5, 0.15, True)
    times: list[float] = []
    cpu_times: list[float] = []
    stages: dict[str, list[float]] = {name: [] for name in STAGES}
    reference: list[float] = []
    for k, d in enumerate(data):
        if k % REFERENCE_EVERY_TICKS == 0:
            reference.append(_time_reference())
        tr = d.truth
        c0 = time.process_time()
        t0 = time.perf_counter()
        status = run_tick(estimator, d.estimator)
        t1 = time.perf_counter()
        nav = NavState(
            t_s=tr.t_s,
            valid=bool(status.aligned and status.position_ok),
            north_m=status.north_m,
            east_m=status.east_m,
            yaw_rad=status.yaw_rad,
            vel_ne_mps=status.vel_ne_mps,
            yaw_rate_radps=status.yaw_rate_radps,
            roll_rad=tr.attitude.roll_rad,
            pitch_rad=tr.attitude.pitch_rad,
        )
        out = drive.step(ControlInputs(tr.t_s, dt_s, nav, goal, True, d.feedback, BATTERY_V))
        t2 = time.perf_counter()
        legs = {
            w: LegState(
                tr.legs[w].alpha_rad,
                tr.legs[w].beta_rad,
                tr.legs[w].alpha_rate_radps,
                tr.legs[w].beta_rate_radps,
            )
            for w in Wheel
        }
        s_state, s_out = suspension_step(
            s_state,
            SuspensionInputs(
                tr.attitude,
                tr.omega_frd_radps,
                legs,
                SuspensionSetpoint(),
                wheel_torque_nm=wheel_torque,
            ),
            susp,
            vehicle,
            dt_s,
        )
        t3 = time.perf_counter()
        spin = {w: tr.wheels[w].spin_rate_radps for w in Wheel}
        left, right = (
            out.signals.get("torque_left_nm", 0.0),
            out.signals.get("torque_right_nm", 0.0),
        )
        t_state, t_out = traction_step(
            t_state,
            TractionInputs(
                SideTorques(left, right),
                s_out.loads.normal_load_n,
                spin,
                nav.forward_speed_mps,
                nav.yaw_rate_radps,
            ),
            trac,
            vehicle,
            dt_s,
        )
        wheel_torque = dict(t_out.wheel_torque_nm)
        t4 = time.perf_counter()
        cpu_times.append(time.process_time() - c0)
        times.append(t4 - t0)
        for name, dt in zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            stages[name].append(dt)
    us = np.array(times) * 1e6
    cpu_us = np.array(cpu_times) * 1e6
    median = float(np.median(us))
    p99 = float(np.percentile(us, 99))
    ref = statistics.median(reference) * 1e6
    return {
        "ticks": len(times),
        "tick_median_us": median,
        "tick_p99_us": p99,
        "tick_max_us": float(np.max(us)),
        "tick_cpu_median_us": float(np.median(cpu_us)),
        "tick_cpu_p99_us": float(np.percentile(cpu_us, 99)),
        "reference_us": ref,
        "tick_per_reference": median / ref,
        "p99_fraction_of_period": p99 * 1e-6 / dt_s,
        **{f"{name}_median_us": statistics.median(v) * 1e6 for name, v in stages.items()},
        **{f"{name}_p99_us": float(np.percentile(v, 99)) * 1e6 for name, v in stages.items()},
    }
