"""Simulated sensor settings (`params/sim/sensors.yaml`): IMU and GPS noise, latency, events.

Noise figures are those of the parts on the rover: a Pixhawk 2 Cube's ICM-20602-class IMU
(SPEC §13: gyro about 4 mdps/√Hz, accelerometer about 100 µg/√Hz) and a u-blox M8/M9-class
GPS (1.5-2.5 m CEP), and the autopilot's yaw with a compass-class error (heading.py).
`mode: perfect` turns every noise, bias and latency off; scheduled outages
and glitches still happen in either mode, so glitch handling can be tested on clean data.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, choice, integer, number, section

__all__ = ["GpsEventParams", "GpsParams", "HeadingParams", "ImuParams", "SensorParams"]


@dataclass(frozen=True)
class ImuParams:
    rate_hz: float = number(50.0, "Hz", 1.0, 1000.0, "rate the bridge samples the IMU at")
    bandwidth_hz: float = number(
        20.0, "Hz", 1.0, 500.0, "noise bandwidth of the autopilot's IMU low-pass (INS_*_FILTER)"
    )
    gyro_noise_density: float = number(
        7.0e-5, "rad/s/sqrt(Hz)", 0.0, 0.1, "gyro white noise density (4 mdps/√Hz)"
    )
    gyro_bias_sigma_radps: float = number(
        0.1, "deg/s", 0.0, 10.0, "gyro turn-on bias left after the autopilot's calibration, 1σ"
    )
    gyro_bias_walk: float = number(
        2.0e-5, "rad/s/sqrt(s)", 0.0, 0.01, "gyro bias random walk (rate random walk)"
    )
    accel_noise_density: float = number(
        1.0e-3, "m/s^2/sqrt(Hz)", 0.0, 1.0, "accelerometer white noise density (100 µg/√Hz)"
    )
    accel_bias_sigma_mps2: float = number(
        0.05, "m/s^2", 0.0, 2.0, "accelerometer bias left after calibration, 1σ"
    )
    accel_bias_walk: float = number(
        1.0e-4, "m/s^2/sqrt(s)", 0.0, 0.1, "accelerometer bias random walk"
    )


@dataclass(frozen=True)
class GpsParams:
    rate_hz: float = number(5.0, "Hz", 1.0, 20.0, "navigation rate (ArduPilot GPS_RATE_MS 200)")
    latency_s: float = number(
        0.2, "s", 0.0, 1.0, "age of a fix when it is delivered (EK3_GPS_DELAY is 220 ms)"
    )
    horizontal_noise_m: float = number(
        1.5, "m", 0.0, 20.0, "white position noise per horizontal axis, 1σ"
    )
    vertical_noise_m: float = number(2.5, "m", 0.0, 40.0, "white altitude noise, 1σ")
    bias_sigma_m: float = number(
        0.1, "m", 0.0, 20.0, "slowly drifting position error per horizontal axis, 1σ"
    )
    bias_time_constant_s: float = number(
        120.0, "s", 1.0, 10000.0, "correlation time of the drifting error (Gauss-Markov)"
    )
    velocity_noise_mps: float = number(
        0.1, "m/s", 0.0, 5.0, "white Doppler velocity noise per axis, 1σ"
    )
    satellites: int = integer(12, "", 0, 64, "satellites used with a good sky view")
    hdop: float = number(0.9, "", 0.5, 50.0, "horizontal dilution of precision with that view")
    outage_satellites: int = integer(3, "", 0, 64, "satellites seen during an outage")


@dataclass(frozen=True)
class HeadingParams:
    """The autopilot's yaw error on a rover with a compass (heading.py)."""

    bias_sigma_rad: float = number(
        2.0,
        "deg",
        0.0,
        90.0,
        "slowly varying yaw error, 1σ (ground anomaly, declination, currents)",
    )
    bias_time_constant_s: float = number(
        300.0, "s", 1.0, 1e5, "its correlation time (first-order Gauss-Markov)"
    )
    hard_iron_rad: float = number(
        2.0, "deg", 0.0, 45.0, "once-per-turn error left by the compass calibration, amplitude"
    )
    noise_rad: float = number(0.2, "deg", 0.0, 30.0, "white noise of the reported yaw, 1σ")


@dataclass(frozen=True)
class GpsEventParams:
    """One outage and one glitch, by simulated time; duration 0 means none."""

    outage_start_s: float = number(0.0, "s", 0.0, 1e6, "start of a GPS outage (no fix)")
    outage_duration_s: float = number(0.0, "s", 0.0, 1e6, "its length; 0 for no outage")
    glitch_start_s: float = number(0.0, "s", 0.0, 1e6, "start of a position glitch")
    glitch_duration_s: float = number(0.0, "s", 0.0, 1e6, "its length; 0 for no glitch")
    glitch_north_m: float = number(0.0, "m", -1000.0, 1000.0, "glitch offset, north")
    glitch_east_m: float = number(0.0, "m", -1000.0, 1000.0, "glitch offset, east")


@dataclass(frozen=True)
class SensorParams:
    mode: str = choice(
        "realistic", ("perfect", "realistic"), "perfect: truth; realistic: noise, bias, latency"
    )
    imu: ImuParams = section(ImuParams)
    gps: GpsParams = section(GpsParams)
    heading: HeadingParams = section(HeadingParams)
    events: GpsEventParams = section(GpsEventParams)

    def __post_init__(self) -> None:
        if self.gps.latency_s * self.gps.rate_hz > 5.0:
            raise ParamError("gps.latency_s spans more than five fixes; the receiver is broken")
