"""Motion-control tuning (`params/tuning/control.yaml`): speed and yaw-rate PIDs per manoeuvre,
the PWM convention, the skid-steer mixer and the command limits.

PWM is RC-style as in the thesis (SPEC §6): 1500 µs neutral, ±500 µs full scale. Throttle
full scale is `full_scale_wheel_torque_nm` on every wheel forward; steering full scale is the
same torque forward on the left wheels and backward on the right (clockwise, FRD).
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, number, section

__all__ = [
    "ControlParams",
    "LimitParams",
    "MixerParams",
    "SpeedGains",
    "SpeedLoopParams",
    "YawRateGains",
    "YawRateLoopParams",
]


@dataclass(frozen=True)
class SpeedGains:
    kp_us_per_mps: float = number(300.0, "us/(m/s)", 0.0, 1e5, "proportional")
    ki_us_per_m: float = number(300.0, "us/m", 0.0, 1e5, "integral (per m/s of error per s)")
    kd_us_s2_per_m: float = number(0.0, "us s^2/m", 0.0, 1e4, "derivative on measured speed")
    ff_us_per_mps: float = number(5.0, "us/(m/s)", 0.0, 1e4, "feed-forward on the setpoint")
    ff_static_us: float = number(
        18.0, "us", 0.0, 500.0, "Coulomb feed-forward (rolling resistance)"
    )


@dataclass(frozen=True)
class YawRateGains:
    kp_us_per_radps: float = number(300.0, "us/(rad/s)", 0.0, 1e5, "proportional")
    ki_us_per_rad: float = number(1000.0, "us/rad", 0.0, 1e5, "integral (per rad/s of error per s)")
    kd_us_s2_per_rad: float = number(0.0, "us s^2/rad", 0.0, 1e4, "derivative on measured rate")
    ff_us_per_radps: float = number(0.0, "us/(rad/s)", 0.0, 1e4, "feed-forward on the setpoint")
    ff_static_us: float = number(113.0, "us", 0.0, 500.0, "Coulomb feed-forward (lateral sliding)")


@dataclass(frozen=True)
class SpeedLoopParams:
    integrator_limit_us: float = number(250.0, "us", 0.0, 500.0, "integral term clamp")
    ff_static_band_mps: float = number(0.05, "m/s", 1e-3, 1.0, "speed over which F_s builds up")
    d_cutoff_hz: float = number(5.0, "Hz", 0.0, 200.0, "derivative low-pass (0 = none)")
    slew_us_per_s: float = number(2500.0, "us/s", 0.0, 1e6, "throttle slew limit (0 = none)")
    rotate: SpeedGains = section(SpeedGains)
    move: SpeedGains = section(SpeedGains)
    approach: SpeedGains = section(SpeedGains)
    stop: SpeedGains = section(SpeedGains)


@dataclass(frozen=True)
class YawRateLoopParams:
    integrator_limit_us: float = number(300.0, "us", 0.0, 500.0, "integral term clamp")
    ff_static_band_radps: float = number(
        3.0, "deg/s", 0.05, 60.0, "yaw rate over which F_s builds up"
    )
    d_cutoff_hz: float = number(5.0, "Hz", 0.0, 200.0, "derivative low-pass (0 = none)")
    slew_us_per_s: float = number(3000.0, "us/s", 0.0, 1e6, "steering slew limit (0 = none)")
    rotate: YawRateGains = section(YawRateGains)
    move: YawRateGains = section(YawRateGains)
    approach: YawRateGains = section(YawRateGains)
    stop: YawRateGains = section(YawRateGains)


@dataclass(frozen=True)
class MixerParams:
    neutral_pwm_us: float = number(1500.0, "us", 1000.0, 2000.0, "RC neutral")
    half_range_pwm_us: float = number(500.0, "us", 100.0, 1000.0, "neutral to full scale")
    full_scale_wheel_torque_nm: float = number(
        20.0, "N m", 0.1, 500.0, "torque per wheel at full throttle (must not exceed the motor)"
    )
    # ArduPilot MOT_STR_THR_MIX: 0.5 scales both back evenly, 1 keeps all of the steering.
    steering_priority: float = number(
        1.0, "", 0.0, 1.0, "on saturation: 0 throttle wins, 0.5 even scaling, 1 steering wins"
    )


@dataclass(frozen=True)
class LimitParams:
    max_speed_mps: float = number(0.5, "m/s", 0.01, 2.0, "commanded speed clamp (competition)")
    # As ArduPilot's ATC_ACCEL_MAX / ATC_DECEL_MAX: the speed loop follows a ramp, not a step,
    # so its integrator does not wind up on the error of a step the plant cannot follow.
    accel_mps2: float = number(
        0.5, "m/s^2", 0.0, 10.0, "speed setpoint ramp while speeding up (0 = none)"
    )
    decel_mps2: float = number(
        1.0, "m/s^2", 0.0, 10.0, "speed setpoint ramp while slowing down (0 = none)"
    )
    # The ramp is also kept within this lead of the measured speed (PX4 re-seeds its speed slew
    # from the vehicle when that is nearer): a rover that cannot follow the ramp (the turn-in
    # after a pivot takes its thrust) is not left behind a setpoint whose error winds up the
    # integrator; while the ramp holds the setpoint and the rover still speeds up towards it,
    # the speed integrator is held too (`motion._loops`).
    speed_lead_mps: float = number(
        0.1, "m/s", 0.01, 2.0, "largest lead of the ramped speed setpoint over the measured speed"
    )
    max_yaw_rate_radps: float = number(90.0, "deg/s", 1.0, 360.0, "commanded yaw rate clamp")
    max_side_speed_mps: float = number(
        0.7, "m/s", 0.05, 5.0, "largest wheel ground speed a command may ask for"
    )
    icr_x_m: float = number(0.0, "m", -1.0, 1.0, "commanded x_ICR from the CoM (Caracciolo)")
    icr_margin_m: float = number(0.05, "m", 0.0, 1.0, "x_ICR kept this far inside the axles")
    stopped_speed_mps: float = number(
        0.06, "m/s", 0.0, 0.5, "in STOP, below this wheel speed the loops reset and release"
    )


@dataclass(frozen=True)
class ControlParams:
    speed: SpeedLoopParams = section(SpeedLoopParams)
    yaw_rate: YawRateLoopParams = section(YawRateLoopParams)
    mixer: MixerParams = section(MixerParams)
    limits: LimitParams = section(LimitParams)

    def __post_init__(self) -> None:
        lo = self.mixer.neutral_pwm_us - self.mixer.half_range_pwm_us
        hi = self.mixer.neutral_pwm_us + self.mixer.half_range_pwm_us
        if lo < 800.0 or hi > 2200.0:
            raise ParamError(f"PWM range {lo:g}-{hi:g} us leaves the RC band 800-2200 us")
