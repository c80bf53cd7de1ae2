"""The emulated knee-sensor board (protocol in `companion.drivers.knee_sensors`)."""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping

from companion.drivers.knee_sensors import CMD_READ_POTS, POT_INPUTS
from companion.drivers.packet_serial import reply_frame
from companion.geometry import Wheel
from companion.params.wiring import KneeSensorWiring

__all__ = ["EmulatedKneeBoard"]


class EmulatedKneeBoard:
    def __init__(self, wiring: KneeSensorWiring) -> None:
        self.wiring = wiring
        self.silent = False
        self._counts = [0] * POT_INPUTS
        self.set_angles(dict.fromkeys(Wheel, 0.0))

    def set_angles(self, beta_rad: Mapping[Wheel, float]) -> None:
        """Knee angles from the plant -> the counts the ADC would read (clamped to its range)."""
        for wheel, angle in beta_rad.items():
            if not math.isfinite(angle):
                raise ValueError(f"knee {int(wheel)} angle {angle} is not finite")
            knee = self.wiring.knees[wheel]
            counts = round(knee.counts(angle))
            self._counts[knee.input] = max(0, min(self.wiring.adc_max_counts, counts))

    def counts(self) -> tuple[int, ...]:
        return tuple(self._counts)

    def handle(self, command: int) -> bytes | None:
        if self.silent or command != CMD_READ_POTS:
            return None
        data = struct.pack(">4H", *self._counts)
        return reply_frame(self.wiring.address, command, data)
