"""The knee-sensor board: four potentiometers giving the knee angles β (wiring contract 3).

The hip angles α come from the leg motors' encoders; the knees are passive (a spring pulls the
lower link back), so their angles are read by a small microcontroller board with four analog
inputs on its own USB serial port (`knee_sensors` in `params/wiring.yaml`).

Board protocol. The board speaks Basicmicro packet serial (`companion.drivers.packet_serial`),
so the same framing, CRC and timing rules apply:

- Address: 0x90 (configurable in the wiring file; outside the RoboClaw range 0x80-0x87 so a
  miswired port cannot be mistaken for a motor controller).
- Command 1, read pots. Send `[0x90][0x01]`; the board replies with four big-endian u16 ADC
  counts, inputs 0 to 3 in order, then the CRC16 (XModem) of `[0x90][0x01]` plus those eight
  bytes: `[in0 hi][in0 lo] ... [in3 hi][in3 lo][CRC hi][CRC lo]`. Counts run 0 to
  `adc_max_counts` (1023 for a 10-bit ADC).
- The board samples its inputs continuously and answers with the latest sample. It ignores a
  packet with an unknown address or command, and discards a packet with a gap over 10 ms
  between bytes. It has no writes, so no acknowledgements.

Calibration per knee, in the wiring file: `counts_at_zero` (leg straight, β = 0) and
`counts_per_deg` (negative for a pot mounted mirrored); β = (counts − counts_at_zero) / slope.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass
from typing import Any

from companion.clock import Clock
from companion.drivers.roboclaw_link import PacketSerialPort, PendingExchange, RoboClawError
from companion.geometry import Wheel
from companion.params.wiring import KneeSensorWiring, LinkParams

__all__ = [
    "CMD_READ_POTS",
    "KneeReading",
    "KneeSensorBoard",
    "KneeSensorError",
]

log = logging.getLogger(__name__)

CMD_READ_POTS = 1
POT_INPUTS = 4


class KneeSensorError(RoboClawError):
    """A reading the board cannot have produced (count above its ADC range)."""


@dataclass(frozen=True)
class KneeReading:
    t_s: float
    counts: dict[Wheel, int]
    beta_rad: dict[Wheel, float]


class KneeSensorBoard:
    """The board on its port; `read()` returns the four knee angles."""

    def __init__(self, port: PacketSerialPort, wiring: KneeSensorWiring, clock: Clock) -> None:
        self.port = port
        self.wiring = wiring
        self._clock = clock

    @classmethod
    def open(
        cls, device: str, baud: int, wiring: KneeSensorWiring, link: LinkParams, clock: Clock
    ) -> KneeSensorBoard:
        return cls(PacketSerialPort(device, baud, link, clock), wiring, clock)

    def close(self) -> None:
        self.port.close()

    def start_read(self) -> PendingExchange:
        """Send the read request; `finish_read` takes the answer (overlapped with other ports)."""
        return self.port.start_read(self.wiring.address, CMD_READ_POTS, 2 * POT_INPUTS)

    def finish_read(self, pending: PendingExchange) -> KneeReading:
        return self._reading(self._counts(self.port.finish(pending)))

    def conclude_read(self, pending: PendingExchange, outcome: Any) -> KneeReading:
        """The reading from a first attempt's outcome (`roboclaw_link.await_replies`)."""
        return self._reading(self._counts(self.port.conclude(pending, outcome)))

    def read_counts(self) -> tuple[int, int, int, int]:
        """Raw counts of inputs 0 to 3."""
        return self._counts(self.port.read(self.wiring.address, CMD_READ_POTS, 2 * POT_INPUTS))

    def _counts(self, data: bytes) -> tuple[int, int, int, int]:
        counts = struct.unpack(">4H", data)
        for index, value in enumerate(counts):
            if value > self.wiring.adc_max_counts:
                raise KneeSensorError(
                    self.port.device,
                    self.wiring.address,
                    CMD_READ_POTS,
                    f"input {index} reads {value}, above the ADC range "
                    f"{self.wiring.adc_max_counts}",
                )
        return counts[0], counts[1], counts[2], counts[3]

    def read(self) -> KneeReading:
        return self._reading(self.read_counts())

    def _reading(self, raw: tuple[int, int, int, int]) -> KneeReading:
        counts = {wheel: raw[knee.input] for wheel, knee in self.wiring.knees.items()}
        beta = {wheel: self.wiring.knees[wheel].angle_rad(c) for wheel, c in counts.items()}
        return KneeReading(self._clock.now_s(), counts, beta)
