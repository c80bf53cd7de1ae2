"""Wheel throttle through the autopilot's own outputs (no RoboClaw on the companion).

The left duty is the mean of wheels 1 and 2, the right of wheels 3 and 4 (the two RoboClaw
channels of a side read one PWM on the prototype). On ArduPilot it goes as RC_CHANNELS_OVERRIDE
of the channels `left_servo`/`right_servo`, passed through to the outputs of the same number
(SERVOn_FUNCTION = 50 + n, "RCINn"), or as MAV_CMD_DO_SET_SERVO on outputs with no function;
on PX4 as MAV_CMD_DO_SET_ACTUATOR (values in [-1, 1], NaN leaves an actuator alone) on the
outputs mapped to "Peripheral via Actuator Set" n. Legs cannot be driven this way.

The commands are acknowledged: an autopilot that refuses them (ArduPilot answers DO_SET_SERVO
on an output that has a function with MAV_RESULT_FAILED, PX4 an actuator set it cannot map)
makes `set_duties` raise `OutputsRefused` until a command is accepted again, so the loop counts
a failing motor command, says so, and stops on the drive fault as it would for a dead RoboClaw.
RC override has no acknowledgement (ArduPilot drops overrides from a system other than
SYSID_MYGCS in silence: deploy/README.md).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.geometry import Wheel
from companion.link.modes import Flavour
from companion.params.wiring import Actuator, ActuatorKind
from companion.runtime.params import AutopilotOutputParams

__all__ = ["AutopilotOutputs", "OutputsRefused", "pwm_us"]

log = logging.getLogger(__name__)

MAV_CMD_DO_SET_SERVO = 183
MAV_CMD_DO_SET_ACTUATOR = 187
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
RC_IGNORE = 65535  # RC_CHANNELS_OVERRIDE: leave this channel alone
RC_CHANNELS = 18


class OutputsRefused(RuntimeError):  # noqa: N818 - what the autopilot did
    """The autopilot refused the last output command."""


def pwm_us(duty: float, params: AutopilotOutputParams) -> int:
    """Duty in [-1, 1] -> PWM (µs) about the neutral, as the RoboClaw's RC input reads it."""
    d = max(-1.0, min(1.0, duty))
    return round(params.pwm_neutral_us + d * params.pwm_span_us)


class AutopilotOutputs:
    """`ActuatorDriver` over MAVLink to the autopilot's outputs."""

    def __init__(
        self,
        mav: Any,
        autopilot_sysid: int,
        flavour: Callable[[], Flavour],
        params: Callable[[], AutopilotOutputParams],
    ) -> None:
        self._mav = mav
        self._sysid = autopilot_sysid
        self._flavour = flavour
        self._params = params
        self.last_sides: tuple[float, float] = (0.0, 0.0)
        self._refused: str | None = None  # the autopilot's last refusal, until an acceptance

    def on_message(self, msg: Any) -> None:
        """Take the autopilot's COMMAND_ACK of an output command."""
        if msg.get_type() != "COMMAND_ACK" or msg.command not in (
            MAV_CMD_DO_SET_SERVO,
            MAV_CMD_DO_SET_ACTUATOR,
        ):
            return
        if msg.get_srcSystem() != self._sysid:
            return
        if msg.result in (MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS):
            self._refused = None
            return
        entry = mavlink.enums["MAV_RESULT"].get(msg.result)
        result = entry.name if entry is not None else str(msg.result)
        self._refused = f"outputs refused: {result}"  # with "motors: ", one STATUSTEXT
        log.warning("autopilot refused output command %d: %s", msg.command, result)

    def set_duties(self, duties: Mapping[Actuator, float]) -> None:
        wheels = {a.wheel: d for a, d in duties.items() if a.kind is ActuatorKind.WHEEL}
        left = [wheels[w] for w in (Wheel.REAR_LEFT, Wheel.FRONT_LEFT) if w in wheels]
        right = [wheels[w] for w in (Wheel.FRONT_RIGHT, Wheel.REAR_RIGHT) if w in wheels]
        self._send(
            sum(left) / len(left) if left else 0.0, sum(right) / len(right) if right else 0.0
        )
        if self._refused is not None:
            raise OutputsRefused(self._refused)

    def stop(self) -> None:
        self._send(0.0, 0.0)

    def read_feedback(self) -> dict[Actuator, MotorFeedback]:
        return {}  # the autopilot's outputs have no encoders

    def close(self) -> None:
        self.stop()

    def _send(self, left: float, right: float) -> None:
        p = self._params()
        left = -left if p.reverse_left else left
        right = -right if p.reverse_right else right
        self.last_sides = (left, right)
        if self._flavour() is Flavour.PX4:
            values = [math.nan] * 6
            values[p.left_actuator - 1] = max(-1.0, min(1.0, left))
            values[p.right_actuator - 1] = max(-1.0, min(1.0, right))
            self._mav.command_long_send(self._sysid, 1, MAV_CMD_DO_SET_ACTUATOR, 0, *values, 0.0)
            return
        if p.method == "do_set_servo":
            for servo, duty in ((p.left_servo, left), (p.right_servo, right)):
                self._mav.command_long_send(
                    self._sysid, 1, MAV_CMD_DO_SET_SERVO, 0, servo, pwm_us(duty, p), 0, 0, 0, 0, 0
                )
            return
        channels = [RC_IGNORE] * RC_CHANNELS
        channels[p.left_servo - 1] = pwm_us(left, p)
        channels[p.right_servo - 1] = pwm_us(right, p)
        self._mav.rc_channels_override_send(self._sysid, 1, *channels)
