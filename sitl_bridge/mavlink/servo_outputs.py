"""ArduPilot's servo outputs: each output's PWM follows its SERVOn_FUNCTION.

As the firmware does it (libraries/SRV_Channel/SRV_Channel_aux.cpp `SRV_Channel::output_ch`,
libraries/AP_ServoRelayEvents `do_set_servo`, libraries/RC_Channel `RC_Channel::has_override`):

- ThrottleLeft/Right (73/74): the rover's own mixer (AR_MotorsUGV). In MANUAL that is the
  skid-steer mix of RC1 steering and RC3 throttle; the bridge has no navigation of its own, so
  in the other modes nothing drives them here. Disarmed they sit at trim.
- RCINn (50 + n) and Manual (1, RCIN of its own number): the RC input of channel n, an RC
  override included, in every mode and armed or not (passthrough is not gated by arming).
  The bridge has no RC receiver: without an override the output sends no pulse.
- None (0) and the few aux functions DO_SET_SERVO may drive: the last DO_SET_SERVO value.
  DO_SET_SERVO on a passthrough output holds until that RC input next changes
  (`ignore_small_rcin_changes`, the channel's dead zone taken as 0).
- Anything else: not driven here (no pulse).

An RC override per channel lasts `RC_OVERRIDE_TIME` s after its last value (simulated time):
negative never times out, 0 disables overrides (the firmware's `has_override`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from sitl_bridge.mavlink.config import ArduPilotOutputParams

__all__ = [
    "FUNCTION_NONE",
    "FUNCTION_RCIN1",
    "OUTPUTS",
    "THROTTLE_LEFT",
    "THROTTLE_RIGHT",
    "ServoState",
    "boot_params",
    "mixer_pwm",
    "output_pwm",
    "override_active",
    "passthrough_channel",
    "set_servo_allowed",
]

OUTPUTS = 16
NEUTRAL_PWM_US = 1500
SPAN_PWM_US = 500.0
FUNCTION_NONE = 0  # SRV_Channel::k_none
FUNCTION_MANUAL = 1  # SRV_Channel::k_manual: RC input of the output's own number
FUNCTION_RCIN1 = 51  # SRV_Channel::k_rcin1 … k_rcin16 = 66
FUNCTION_RCIN16 = 66
THROTTLE_LEFT = 73  # SRV_Channel::k_throttleLeft
THROTTLE_RIGHT = 74  # SRV_Channel::k_throttleRight
# AP_ServoRelayEvents::do_set_servo accepts these functions only (none, manual, sprayer pump
# 22 and spinner 23, gripper 28, RCIN1-16); on any other it answers "Channel n is already in
# use" and the command handler MAV_RESULT_FAILED.
_SET_SERVO_FUNCTIONS = frozenset(
    {FUNCTION_NONE, FUNCTION_MANUAL, 22, 23, 28, *range(FUNCTION_RCIN1, FUNCTION_RCIN16 + 1)}
)


@dataclass(frozen=True)
class ServoState:
    """A DO_SET_SERVO value on one output, and the RC input it was set over (passthrough)."""

    pwm_us: int
    rc_in_us: int  # the passthrough's RC input when it was set (0 = none)


def set_servo_allowed(function: int) -> bool:
    return function in _SET_SERVO_FUNCTIONS


def passthrough_channel(function: int, output: int) -> int | None:
    """The RC channel (1-based) an output passes through, or None."""
    if FUNCTION_RCIN1 <= function <= FUNCTION_RCIN16:
        return function - FUNCTION_RCIN1 + 1
    if function == FUNCTION_MANUAL:
        return output
    return None


def override_active(set_t_s: float, now_s: float, timeout_s: float) -> bool:
    """RC_Channel::has_override of a value set at `set_t_s`: a negative timeout never
    expires, 0 disables overrides."""
    return timeout_s < 0 or now_s - set_t_s < timeout_s


def boot_params(o: ArduPilotOutputParams) -> dict[str, float]:
    """The ArduPilot parameters the bridge boots with besides the defaults: the functions of
    the wheel outputs and SYSID_MYGCS (`outputs` in `sim/bridge.yaml`), as a parameter file
    loaded on the Cube sets them."""
    return {
        f"SERVO{o.left_output}_FUNCTION": o.left_function,
        f"SERVO{o.right_output}_FUNCTION": o.right_function,
        "SYSID_MYGCS": o.gcs_sysid,
    }


def mixer_pwm(rc_in_us: Mapping[int, int]) -> tuple[int, int] | None:
    """MANUAL: ThrottleLeft/Right PWM from RC1 steering and RC3 throttle (AR_MotorsUGV's
    skid-steer mix, left = throttle + steering, right = throttle − steering, clipped), or None
    with no RC input on either."""
    if 1 not in rc_in_us and 3 not in rc_in_us:
        return None
    steer = (rc_in_us.get(1, NEUTRAL_PWM_US) - NEUTRAL_PWM_US) / SPAN_PWM_US
    throttle = (rc_in_us.get(3, NEUTRAL_PWM_US) - NEUTRAL_PWM_US) / SPAN_PWM_US
    left = max(-1.0, min(1.0, throttle + steer))
    right = max(-1.0, min(1.0, throttle - steer))
    return (
        round(NEUTRAL_PWM_US + SPAN_PWM_US * left),
        round(NEUTRAL_PWM_US + SPAN_PWM_US * right),
    )


def output_pwm(
    output: int,
    function: int,
    armed: bool,
    mixed: tuple[int, int] | None,
    rc_in_us: Mapping[int, int],
    servo: ServoState | None,
) -> int:
    """PWM (µs, 0 = no pulse) on `output` (1-based) given its function. `mixed`: the rover
    mixer's (left, right) PWM when it drives them, `rc_in_us`: RC input by channel (live
    overrides), `servo`: the output's DO_SET_SERVO value if any."""
    if function in (THROTTLE_LEFT, THROTTLE_RIGHT):
        if not armed:
            return NEUTRAL_PWM_US  # the motors library outputs trim when disarmed
        if mixed is None:
            return 0
        return mixed[0] if function == THROTTLE_LEFT else mixed[1]
    channel = passthrough_channel(function, output)
    if channel is not None:
        rc_in = rc_in_us.get(channel, 0)
        if servo is not None and rc_in == servo.rc_in_us:
            return servo.pwm_us  # DO_SET_SERVO holds until the RC input moves
        return rc_in
    if set_servo_allowed(function) and servo is not None:
        return servo.pwm_us
    return 0
