"""Tuning of the active suspension (`params/tuning/suspension.yaml`).

The three loops of the thesis (§4.2, SPEC §7) act on the chassis, not on single legs: the pitch
and roll loops output a correction of the chassis angle (rad), the ride height loop one of its
height (m). The mixer turns them into hip-angle targets from the leg geometry at the current
pose, and a stiff inner joint loop with the weight feed-forward turns those into hip torques;
the gains keep their meaning when the legs move and do not depend on how a motor is mounted.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, choice, flag, number, section

__all__ = [
    "AttitudeLoopParams",
    "HeightLoopParams",
    "JointParams",
    "LoadParams",
    "MixingParams",
    "PitchLoopParams",
    "SuspensionParams",
]


@dataclass(frozen=True)
class AttitudeLoopParams:
    """PD (optionally PID) on one chassis angle; output a correction of that angle.

    The output is the tilt the legs are asked to add to the chassis' present one: kp = 1 asks,
    each tick, for the whole error; the integrator holds what the joint loop's own offset
    needs.
    """

    target_rad: float = number(0.0, "deg", -15.0, 15.0, "angle held when no manoeuvre asks")
    kp: float = number(1.0, "", 0.0, 20.0, "correction per unit of angle error")
    ki_per_s: float = number(6.0, "1/s", 0.0, 50.0, "integral gain")
    kd_s: float = number(0.05, "s", 0.0, 5.0, "derivative gain on the gyro's rate")
    i_max_rad: float = number(
        15.0, "deg", 0.0, 45.0, "integrator limit (the steepest slope levelled)"
    )
    out_max_rad: float = number(20.0, "deg", 0.0, 60.0, "loop output limit")


@dataclass(frozen=True)
class PitchLoopParams(AttitudeLoopParams):
    """The pitch loop: stiffer and better damped than roll's defaults.

    Tuned with the companion driving the PyBullet rover through its RoboClaws
    (tests/test_integration_sitl_suspension.py): its speed loop steps the wheel torque at the
    throttle slew rate, and the reaction of that step about the axles rocked the chassis 1.5°
    with roll's gains; these hold it within 0.5°. Roll sees no such step on a straight drive.
    """

    kp: float = number(2.0, "", 0.0, 20.0, "correction per unit of angle error")
    kd_s: float = number(0.3, "s", 0.0, 5.0, "derivative gain on the gyro's rate")


@dataclass(frozen=True)
class HeightLoopParams:
    """PID on the ride height; its output moves the corners, the weight feed-forward holds them."""

    target_m: float = number(0.43, "m", 0.15, 1.0, "reference point above the ground plane")
    kp: float = number(1.0, "", 0.0, 20.0, "correction per unit of height error")
    ki_per_s: float = number(1.0, "1/s", 0.0, 50.0, "integral gain")
    kd_s: float = number(0.05, "s", 0.0, 5.0, "derivative gain on the legs' rate")
    i_max_m: float = number(0.15, "m", 0.0, 1.0, "integrator limit")
    out_max_m: float = number(0.2, "m", 0.0, 1.0, "loop output limit")
    weight_feedforward: bool = flag(True, "hold the weight with a feed-forward from the load model")


@dataclass(frozen=True)
class MixingParams:
    leg_torque_max_nm: float = number(
        80.0, "N m", 1.0, 1000.0, "leg torque limit (also capped by the leg motor's stall torque)"
    )
    priority: str = choice(
        "pitch_roll_height",
        ("pitch_roll_height", "roll_pitch_height"),
        "order in which the joint range keeps the loops",
    )
    alpha_margin_rad: float = number(
        3.0, "deg", 0.0, 30.0, "hip targets stay this far inside the joint limits"
    )
    traction_feedforward: bool = flag(True, "cancel the hip moment of the wheels' drive forces")


@dataclass(frozen=True)
class JointParams:
    """The inner hip loop: a stiff joint PD about each target, on top of the feed-forward."""

    alpha_rad: float = number(70.0, "deg", 0.0, 120.0, "hip angle every leg holds in mode hold")
    kp_nm_per_rad: float = number(400.0, "N m/rad", 0.0, 1e5, "joint stiffness")
    kd_nms_per_rad: float = number(8.0, "N m s/rad", 0.0, 1e4, "joint damping")


@dataclass(frozen=True)
class LoadParams:
    """Weights of the quasi-static balance (SPEC §5) that estimates the wheel loads."""

    use_knee_springs: bool = flag(True, "use the knee springs' torque (from beta) as a measurement")
    use_hip_torques: bool = flag(True, "use the hip torques last commanded as a measurement")
    use_wheel_torques: bool = flag(True, "use the wheel torques last commanded as a measurement")
    use_accelerometer: bool = flag(False, "balance the measured specific force, not gravity alone")
    knee_sigma_nm: float = number(2.0, "N m", 0.01, 100.0, "knee spring torque uncertainty")
    hip_sigma_nm: float = number(
        30.0, "N m", 0.01, 100.0, "hip torque uncertainty (gearbox friction)"
    )
    wheel_sigma_nm: float = number(0.5, "N m", 0.01, 100.0, "wheel torque uncertainty")
    prior_sigma_n: float = number(
        60.0, "N", 1.0, 1e4, "spread of contact forces about the equal-compliance share"
    )
    end_stop_margin_rad: float = number(
        3.0, "deg", 0.0, 30.0, "knee readings this close to a stop are not used"
    )
    friction_coefficient: float = number(
        0.6, "", 0.05, 2.0, "a wheel torque tells the contact force only up to mu N r"
    )
    rolling_resistance: float = number(
        0.06, "", 0.0, 1.0, "soil compaction resistance over normal load, through the axle"
    )
    resistance_sharpness_s_per_m: float = number(
        50.0, "s/m", 0.1, 1e4, "k of the resistance's smoothed sign (2/pi) atan(k r omega)"
    )


@dataclass(frozen=True)
class SuspensionParams:
    mode: str = choice(
        "active", ("active", "hold"), "active loops, or every hip held at joint.alpha"
    )
    pitch: PitchLoopParams = section(PitchLoopParams)
    roll: AttitudeLoopParams = section(AttitudeLoopParams)
    height: HeightLoopParams = section(HeightLoopParams)
    mixing: MixingParams = section(MixingParams)
    joint: JointParams = section(JointParams)
    loads: LoadParams = section(LoadParams)

    def __post_init__(self) -> None:
        for name, loop in (("pitch", self.pitch), ("roll", self.roll)):
            if loop.i_max_rad > loop.out_max_rad:
                raise ParamError(f"{name}.i_max_deg must not exceed {name}.out_max_deg")
        if self.height.i_max_m > self.height.out_max_m:
            raise ParamError("height.i_max_m must not exceed height.out_max_m")
