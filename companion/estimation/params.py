"""Estimator tuning (`params/tuning/estimation.yaml`): noises, gates, glitch and outage bounds.

Process noises are spectral densities (variance per second), so the tuning does not change
with the IMU rate. Gates are in standard deviations, as ArduPilot's EK3_*_I_GATE are (in
percent there: 500 = 5σ).
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, choice, integer, number, section

__all__ = [
    "EstimationParams",
    "GpsFusionParams",
    "HeadingParams",
    "HealthParams",
    "OdometryParams",
    "OutputParams",
    "ProcessParams",
]


@dataclass(frozen=True)
class ProcessParams:
    gyro_noise: float = number(
        0.002, "rad/s/sqrt(Hz)", 1e-6, 1.0, "yaw-rate noise: gyro noise plus tilt and vibration"
    )
    accel_noise: float = number(
        0.05, "m/s^2/sqrt(Hz)", 1e-5, 10.0, "forward acceleration noise, unmodelled terms included"
    )
    lateral_speed_noise: float = number(
        0.005, "m/s/sqrt(Hz)", 0.0, 5.0, "sideways sliding of the chassis driving straight"
    )
    lateral_turn_noise: float = number(
        0.05, "m/s/sqrt(Hz) per rad/s", 0.0, 5.0, "extra sideways sliding per unit of yaw rate"
    )
    gyro_bias_walk: float = number(1e-4, "rad/s/sqrt(s)", 0.0, 0.1, "yaw-rate bias random walk")
    accel_bias_walk: float = number(
        1e-3, "m/s^2/sqrt(s)", 0.0, 1.0, "forward accelerometer bias random walk"
    )
    odometry_scale_walk: float = number(
        1e-3, "1/sqrt(s)", 0.0, 1.0, "random walk of the odometry scale error (soil changes)"
    )
    max_dt_s: float = number(
        0.1, "s", 0.001, 1.0, "longest prediction step; longer IMU gaps are clamped"
    )


@dataclass(frozen=True)
class GpsFusionParams:
    delay_s: float = number(
        0.2, "s", 0.0, 0.5, "age of a fix on arrival (EK3_GPS_DELAY 220 ms): aligned to it"
    )
    pos_noise_m: float = number(
        0.5, "m", 0.05, 50.0, "floor of the white position noise per axis (EK3_POSNE_M_NSE)"
    )
    vel_noise_mps: float = number(
        0.1, "m/s", 0.01, 10.0, "floor of the velocity noise per axis (u-blox Doppler)"
    )
    bias_sigma_m: float = number(
        0.1, "m", 0.0, 20.0, "receiver's slowly drifting position error per axis, 1σ"
    )
    bias_time_constant_s: float = number(
        120.0, "s", 1.0, 10000.0, "its correlation time (a Gauss-Markov state of the filter)"
    )
    pos_gate_sigma: float = number(5.0, "sigma", 1.0, 100.0, "position innovation gate")
    vel_gate_sigma: float = number(5.0, "sigma", 1.0, 100.0, "velocity innovation gate")
    min_fix_type: int = integer(3, "", 2, 6, "GPS_FIX_TYPE needed to use a fix (3 = 3D)")
    min_satellites: int = integer(6, "", 4, 30, "satellites needed to use a fix")
    max_h_acc_m: float = number(
        5.0, "m", 0.1, 100.0, "fixes reporting a worse horizontal accuracy are not used"
    )
    glitch_timeout_s: float = number(
        7.0, "s", 0.5, 120.0, "position rejected this long: accept the GPS as having moved on"
    )
    glitch_radius_m: float = number(
        25.0, "m", 1.0, 500.0, "innovation spread above which the GPS is accepted (GLITCH_RAD)"
    )
    lost_timeout_s: float = number(1.0, "s", 0.2, 30.0, "no usable fix this long: dead reckoning")


@dataclass(frozen=True)
class OdometryParams:
    speed_noise_mps: float = number(
        0.02, "m/s", 0.001, 5.0, "forward-speed noise of the wheel encoders at no slip"
    )
    slip_noise_gain: float = number(
        1.0, "", 0.0, 100.0, "extra noise per unit of |slip ratio| × wheel speed"
    )
    turn_noise_gain: float = number(
        1.0, "", 0.0, 100.0, "extra noise per m/s of half the left-right speed difference (skid)"
    )
    gate_sigma: float = number(5.0, "sigma", 1.0, 100.0, "odometry innovation gate")
    scale_min_speed_mps: float = number(
        0.1, "m/s", 0.0, 5.0, "mean wheel speed below which odometry leaves the scale state alone"
    )
    stationary_speed_mps: float = number(
        0.005, "m/s", 0.0, 0.5, "both sides slower than this: standing still, gyro bias fused"
    )
    stationary_rate_noise: float = number(
        0.002, "rad/s", 1e-5, 1.0, "yaw-rate noise when standing still (vibration, wind)"
    )


@dataclass(frozen=True)
class HeadingParams:
    use: str = choice(
        "fuse",
        ("init", "fuse", "off"),
        "autopilot yaw: initial heading only, fused continuously, or unused",
    )
    noise_rad: float = number(
        3.0, "deg", 0.1, 90.0, "slowly varying autopilot yaw error, 1σ (compass, its EKF)"
    )
    bias_time_constant_s: float = number(
        300.0, "s", 1.0, 10000.0, "its correlation time (a Gauss-Markov state of the filter)"
    )
    white_noise_rad: float = number(
        0.5, "deg", 0.01, 30.0, "fast autopilot yaw noise, 1σ, at the fusion interval"
    )
    interval_s: float = number(
        0.2, "s", 0.0, 60.0, "fuse it at most this often (its fast noise is white at this rate)"
    )
    gate_sigma: float = number(5.0, "sigma", 1.0, 100.0, "heading innovation gate")


@dataclass(frozen=True)
class HealthParams:
    max_horizontal_sigma_m: float = number(
        2.5, "m", 0.1, 100.0, "above this 1σ position uncertainty the rover holds"
    )
    resume_horizontal_sigma_m: float = number(
        1.5, "m", 0.05, 100.0, "after that, fit to drive again only below this (hysteresis)"
    )
    start_horizontal_sigma_m: float = number(
        0.3, "m", 0.01, 100.0, "the rover first drives only below this 1σ uncertainty"
    )
    signal_rate_hz: float = number(
        1.0, "Hz", 0.0, 10.0, "state, σ and innovation test ratios as NAMED_VALUE_FLOAT (0: off)"
    )
    init_speed_sigma_mps: float = number(0.1, "m/s", 0.001, 10.0, "initial speed uncertainty")
    init_gyro_bias_sigma_radps: float = number(
        0.5, "deg/s", 0.0, 20.0, "initial gyro bias uncertainty"
    )
    init_accel_bias_sigma_mps2: float = number(
        0.2, "m/s^2", 0.0, 5.0, "initial accelerometer bias uncertainty"
    )
    init_odometry_scale_error: float = number(
        0.15,
        "",
        -0.5,
        0.5,
        "odometry scale error k at the start: how fast the encoders read on this soil (calibrated)",
    )
    init_odometry_scale_sigma: float = number(
        0.05,
        "",
        0.0,
        1.0,
        "initial uncertainty of the slip-corrected odometry scale (wheels may read 10-15 % fast)",
    )


@dataclass(frozen=True)
class OutputParams:
    time_constant_s: float = number(
        3.0,
        "s",
        0.0,
        5.0,
        "the filter's corrections reach the controllers with this lag (EK3_TAU_OUTPUT); 0: at once",
    )


@dataclass(frozen=True)
class EstimationParams:
    process: ProcessParams = section(ProcessParams)
    gps: GpsFusionParams = section(GpsFusionParams)
    odometry: OdometryParams = section(OdometryParams)
    heading: HeadingParams = section(HeadingParams)
    health: HealthParams = section(HealthParams)
    output: OutputParams = section(OutputParams)

    def __post_init__(self) -> None:
        if self.gps.glitch_timeout_s <= self.gps.lost_timeout_s:
            raise ParamError("gps.glitch_timeout_s must exceed gps.lost_timeout_s")
        if self.health.resume_horizontal_sigma_m > self.health.max_horizontal_sigma_m:
            raise ParamError(
                "health.resume_horizontal_sigma_m must not exceed max_horizontal_sigma_m"
            )
        if self.health.start_horizontal_sigma_m > self.health.max_horizontal_sigma_m:
            raise ParamError(
                "health.start_horizontal_sigma_m must not exceed max_horizontal_sigma_m"
            )
