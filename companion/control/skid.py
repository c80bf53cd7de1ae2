"""PWM to torque and the skid-steer split (SPEC §6, thesis §4.1).

Throttle and steering PWM become fractions of full scale, t and s in [-1, 1]; the sides get
left = t + s, right = t − s (FRD: positive steering turns clockwise, so the left side pushes
harder), times the side's full-scale torque.

Saturation, |t| + |s| > 1: one side would need more than full torque. What wins is the
`steering_priority` p, with the meaning of ArduPilot's MOT_STR_THR_MIX: at p = 0.5 both are
scaled back evenly by 1 / (|t| + |s|); from 0.5 to 1 steering keeps more of its demand, up to
all of it at p = 1, and throttle gets what is left, 1 − |s|; below 0.5 throttle is kept the same
way. PX4's differential-drive kinematics always keeps the yaw rate and trims the forward speed.
Our default is p = 1, steering wins: on sand the yaw moment needed to slide the wheels sideways
is the scarce resource (a turn stalls below it), while losing some forward thrust only slows the
rover down for a moment. Keeping the turn keeps the rover on its line; keeping speed would push
it off the path exactly where it has to turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.control.params import MixerParams
from companion.geometry import Wheel

__all__ = [
    "MixResult",
    "SideTorques",
    "equal_split",
    "fraction_to_pwm",
    "headroom",
    "mix",
    "pwm_to_fraction",
    "side_torques",
]


@dataclass(frozen=True)
class SideTorques:
    """Torque demand of each side, the sum over its two wheels (output shafts, forward +)."""

    left_nm: float
    right_nm: float


@dataclass(frozen=True)
class MixResult:
    left: float  # fraction of the side's full-scale torque, [-1, 1]
    right: float
    throttle: float  # after saturation handling
    steering: float
    throttle_limited: bool
    steering_limited: bool


def pwm_to_fraction(pwm_us: float, mixer: MixerParams) -> float:
    """RC PWM to a fraction of full scale, clipped to [-1, 1]."""
    frac = (pwm_us - mixer.neutral_pwm_us) / mixer.half_range_pwm_us
    return max(-1.0, min(1.0, frac))


def fraction_to_pwm(fraction: float, mixer: MixerParams) -> float:
    return mixer.neutral_pwm_us + max(-1.0, min(1.0, fraction)) * mixer.half_range_pwm_us


def _lerp(x: float, x0: float, x1: float, y0: float, y1: float) -> float:
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def mix(throttle: float, steering: float, steering_priority: float) -> MixResult:
    """Split throttle and steering fractions into side fractions, saturation handled."""
    t0 = max(-1.0, min(1.0, throttle))
    s0 = max(-1.0, min(1.0, steering))
    t, s = t0, s0
    total = abs(t) + abs(s)
    if total > 1.0:
        fair = 1.0 / total
        if steering_priority >= 0.5:
            s *= _lerp(steering_priority, 0.5, 1.0, fair, 1.0)
            t = math.copysign(1.0 - abs(s), t)
        else:
            t *= _lerp(steering_priority, 0.5, 0.0, fair, 1.0)
            s = math.copysign(1.0 - abs(t), s)
    return MixResult(
        left=t + s,
        right=t - s,
        throttle=t,
        steering=s,
        throttle_limited=abs(t) < abs(t0) or t0 != throttle,
        steering_limited=abs(s) < abs(s0) or s0 != steering,
    )


def headroom(steering: float, throttle: float, steering_priority: float) -> tuple[float, float]:
    """What the mixer leaves the loop that loses on saturation, as a fraction of full scale.

    With steering winning (priority ≥ 0.5) the throttle headroom is the share of a full-scale
    throttle demand `mix` keeps beside this steering, and the steering headroom is 1; with
    throttle winning the reverse. The losing loop's PID gets its output limited to it, so its
    integrator does not wind up against a cut it cannot see (as ArduPilot's motor limit flags
    stop the speed and steering integrators).
    """
    if steering_priority >= 0.5:
        return abs(mix(1.0, steering, steering_priority).throttle), 1.0
    return 1.0, abs(mix(throttle, 1.0, steering_priority).steering)


def side_torques(result: MixResult, mixer: MixerParams) -> SideTorques:
    """Side fractions to side torque demands: each side has two wheels at full scale."""
    side_full_nm = 2.0 * mixer.full_scale_wheel_torque_nm
    return SideTorques(result.left * side_full_nm, result.right * side_full_nm)


def equal_split(torques: SideTorques) -> dict[Wheel, float]:
    """Per-wheel torques with traction control off: each side's torque halved."""
    return {w: 0.5 * (torques.left_nm if w.is_left else torques.right_nm) for w in Wheel}
