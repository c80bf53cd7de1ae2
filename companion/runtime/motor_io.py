"""The loop's edge to the motor drives: every driver call guarded, every fault told to the GCS.

A driver fault never stops the loop: a lost write is counted and retried next tick (the
drives' serial timeout stops the motors if it persists), a lost read gives no feedback for the
tick, and each is announced once when it starts and once when it clears.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from companion.drivers.knee_sensors import KneeReading
from companion.drivers.roboclaw_actuators import ActuatorDriver, MotorFeedback
from companion.gcs.status import Announcer
from companion.params.wiring import Actuator
from companion.runtime.drive_fault import CURRENT_ERROR_MASK

__all__ = ["MotorIO"]

log = logging.getLogger(__name__)

MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_INFO = 6


class MotorIO:
    def __init__(self, actuators: ActuatorDriver, announcer: Announcer) -> None:
        self.actuators = actuators
        self.announcer = announcer
        self.command_faults = 0
        self.command_failing = False
        self.drive_battery_v = math.nan  # the lowest of the drives' readings
        self.current_error: str | None = None  # of the latest health read
        self._next_health_s = 0.0

    def health(self, t_s: float, interval_s: float) -> None:
        """The drives' battery voltage and error flags, every `interval_s`."""
        read = getattr(self.actuators, "read_health", None)
        if read is None or t_s < self._next_health_s:
            return
        self._next_health_s = t_s + interval_s
        try:
            units = read()
        except Exception as exc:
            self.announcer.say_on_change("health", MAV_SEVERITY_WARNING, f"motors: {exc}")
            return
        for unit in units:
            flags = ", ".join(unit.flags) or "ok"
            severity = MAV_SEVERITY_WARNING if unit.status_bits else MAV_SEVERITY_INFO
            topic = f"health {unit.port} {unit.address}"
            if unit.status_bits or topic in self.announcer.topics:
                self.announcer.say_on_change(topic, severity, f"{unit.port}: {flags}")
        if units:
            self.drive_battery_v = min(unit.battery_v for unit in units)
        tripped = [u for u in units if u.status_bits & CURRENT_ERROR_MASK]
        self.current_error = (
            "; ".join(f"{u.port} 0x{u.address:02X}: {', '.join(u.flags)}" for u in tripped)
            if tripped
            else None
        )

    def on_message(self, msg: Any) -> None:
        """A message from the autopilot, for a backend that listens (autopilot outputs: the
        acknowledgements of its commands)."""
        take = getattr(self.actuators, "on_message", None)
        if take is not None:
            take(msg)

    def command(self, duties: dict[Actuator, float]) -> None:
        try:
            self.actuators.set_duties(duties)
        except Exception as exc:
            # A lost or refused write: the drives' serial timeout stops the motors if this
            # persists; the loop goes on and tries again next tick.
            self.command_faults += 1
            self.command_failing = True
            self.announcer.say_on_change("command", MAV_SEVERITY_WARNING, f"motors: {exc}")
        else:
            if self.command_failing:
                self.command_failing = False
                self.announcer.say_on_change("command", MAV_SEVERITY_INFO, "motors: commands ok")

    def feedback(self) -> dict[Actuator, MotorFeedback]:
        try:
            return self.actuators.read_feedback()
        except Exception as exc:  # a driver fault must not stop the loop: report it, go on
            self.announcer.say_on_change("feedback", MAV_SEVERITY_WARNING, f"motors: {exc}")
            return {}

    def knees(self) -> KneeReading | None:
        read = getattr(self.actuators, "read_knees", None)
        if read is None:
            return None
        try:
            reading: KneeReading | None = read()
        except Exception as exc:  # no knee angles this tick: the suspension stands down
            self.announcer.say_on_change("knees", MAV_SEVERITY_WARNING, f"knee sensors: {exc}")
            return None
        if "knees" in self.announcer.topics:
            self.announcer.say_on_change("knees", MAV_SEVERITY_INFO, "knee sensors: ok")
        return reading
