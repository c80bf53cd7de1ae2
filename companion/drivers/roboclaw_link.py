"""One packet-serial port (pyserial): exchanges with ACK and CRC checks, bounded retries.

Opens any serial device path: a RoboClaw's USB CDC port (`/dev/ttyACM0`, or the udev name
`/dev/roboclaw_wheels_front`) on the rover, a pseudo-terminal of the SITL bridge in simulation.

Timing. The wire runs in real time even when the control loop runs on simulated time (in
lockstep the simulated clock stands still while the companion waits for a reply), so waiting
for bytes is a blocking read bounded by the port: `reply_timeout_s` for a whole reply and the
manual's 10 ms between bytes (pyserial's `inter_byte_timeout`, the same rule the controller
applies to what it receives). After a failed attempt the port is drained until the line has
been quiet for 10 ms, so the controller has discarded any half packet before the retry
(manual, "Packet Timeout"). The injected clock stamps the last good exchange for health checks.
"""

from __future__ import annotations

import logging
import os
import struct
import termios
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import serial

from companion.clock import Clock
from companion.drivers.packet_serial import (
    ACK,
    INTER_BYTE_GAP_S,
    read_request,
    split_reply,
    write_frame,
)
from companion.params.wiring import LinkParams

__all__ = [
    "PacketSerialPort",
    "PendingExchange",
    "RoboClawConfigError",
    "RoboClawCrcError",
    "RoboClawError",
    "RoboClawNack",
    "RoboClawPortError",
    "RoboClawTimeout",
]

log = logging.getLogger(__name__)

_VERSION_MAX_BYTES = 48  # manual, command 21: "returns up to 48 bytes"
# A device gone (USB unplugged, the bridge's pty closed): pyserial raises its own error, the
# OS error, or from tcflush termios.error, which is neither.
_PORT_ERRORS = (serial.SerialException, OSError, termios.error)


class RoboClawError(Exception):
    """A packet-serial exchange that failed; says which port, unit and command."""

    def __init__(self, device: str, address: int, command: int, what: str) -> None:
        super().__init__(f"{device} unit 0x{address:02X} command {command}: {what}")
        self.device = device
        self.address = address
        self.command = command


class RoboClawTimeout(RoboClawError):  # noqa: N818 - the name RoboClaw users know
    """No reply, or a reply cut short, within the timeout."""


class RoboClawCrcError(RoboClawError):
    """A reply whose CRC does not match the address, command and data."""


class RoboClawNack(RoboClawError):  # noqa: N818 - NACK is the protocol's word
    """A write answered with a byte other than the 0xFF acknowledgement."""


class RoboClawConfigError(RoboClawError):
    """A setting that does not read back as it was written."""


class RoboClawPortError(RoboClawError):
    """The serial device cannot be opened, read or written."""


@dataclass(frozen=True)
class PendingExchange:
    """A packet sent on a port whose answer has not been read yet."""

    address: int
    command: int
    frame: bytes
    receive: Callable[[], Any]


class PacketSerialPort:
    """A serial device carrying packet serial to one or more units."""

    def __init__(self, device: str, baud: int, link: LinkParams, clock: Clock) -> None:
        self.device = device
        self._link = link
        self._clock = clock
        try:
            self._serial: Any = serial.Serial(
                port=device,
                baudrate=baud,
                timeout=link.reply_timeout_s,
                inter_byte_timeout=INTER_BYTE_GAP_S,
                write_timeout=max(0.1, link.reply_timeout_s),
                exclusive=True,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise RoboClawPortError(device, 0, 0, f"cannot open serial port: {exc}") from exc
        self._serial.reset_input_buffer()
        self.last_ok_s: float | None = None
        self.attempts = 0
        self.failures = 0

    def close(self) -> None:
        self._serial.close()

    # ---- exchanges ----------------------------------------------------------------------

    def write(self, address: int, command: int, payload: bytes = b"") -> None:
        """Send a write command and insist on its 0xFF acknowledgement."""
        self.finish(self.start_write(address, command, payload))

    def read(self, address: int, command: int, data_bytes: int) -> bytes:
        """Send a read command; return its `data_bytes` of data after checking the CRC."""
        result: bytes = self.finish(self.start_read(address, command, data_bytes))
        return result

    def read_text(self, address: int, command: int) -> bytes:
        """A read whose data is text ended by line feed and NUL (command 21)."""

        def receive() -> bytes:
            data = bytearray()
            while not data.endswith(b"\n\x00"):
                if len(data) > _VERSION_MAX_BYTES:
                    raise RoboClawTimeout(self.device, address, command, "text not terminated")
                data += self._read(1, address, command)
            data += self._read(2, address, command)
            return self._checked(address, command, bytes(data))

        result: bytes = self.finish(
            self._start(address, command, read_request(address, command), receive)
        )
        return result

    # Split exchanges: `start_*` sends the packet, `finish` waits for the answer (retrying
    # as `write`/`read` do). Starting one exchange on each of several ports before finishing
    # any overlaps their round trips, which over USB cost a millisecond or more each.

    def start_write(self, address: int, command: int, payload: bytes = b"") -> PendingExchange:
        def receive() -> None:
            ack = self._read(1, address, command)
            if ack[0] != ACK:
                raise RoboClawNack(
                    self.device, address, command, f"acknowledged with 0x{ack[0]:02X}, not 0xFF"
                )

        return self._start(address, command, write_frame(address, command, payload), receive)

    def start_read(self, address: int, command: int, data_bytes: int) -> PendingExchange:
        def receive() -> bytes:
            return self._checked(address, command, self._read(data_bytes + 2, address, command))

        return self._start(address, command, read_request(address, command), receive)

    def finish(self, pending: PendingExchange) -> Any:
        """The answer to a started exchange, after at most `retries` further attempts."""
        tries = 1 + self._link.retries
        attempt = 1
        while True:
            try:
                result = pending.receive()
            except (RoboClawTimeout, RoboClawCrcError, RoboClawNack) as exc:
                self.failures += 1
                if attempt == tries:
                    log.warning("%s (after %d attempts)", exc, tries)
                    raise
                log.debug("%s; attempt %d of %d", exc, attempt, tries)
                self._drain_until_quiet(pending.address, pending.command)
                attempt += 1
                self.attempts += 1
                self._send(pending.frame, pending.address, pending.command)
                continue
            self.last_ok_s = self._clock.now_s()
            return result

    # ---- pieces -------------------------------------------------------------------------

    def _start(
        self, address: int, command: int, frame: bytes, receive: Callable[[], Any]
    ) -> PendingExchange:
        self.attempts += 1
        self._send(frame, address, command)
        return PendingExchange(address, command, frame, receive)

    def _send(self, frame: bytes, address: int, command: int) -> None:
        try:
            self._serial.reset_input_buffer()
            # No flush (tcdrain) after it: the send is done once the kernel holds the whole
            # frame, and waiting for the line to drain too only delays the start of the
            # reply's wait, thirteen times a tick. pyserial keeps the device non-blocking, so
            # one os.write hands the kernel what fits; pyserial's write (bounded by
            # write_timeout) sends any rest. A frame is a few bytes, so the first write takes
            # it whole, without pyserial's select for writability after it.
            try:
                sent = os.write(self._serial.fileno(), frame)
            except BlockingIOError:
                sent = 0
            if sent < len(frame):
                self._serial.write(frame[sent:])
        except _PORT_ERRORS as exc:
            raise RoboClawPortError(self.device, address, command, f"write failed: {exc}") from exc

    def _read(self, n: int, address: int, command: int) -> bytes:
        try:
            data = bytes(self._serial.read(n))
        except _PORT_ERRORS as exc:
            raise RoboClawPortError(self.device, address, command, f"read failed: {exc}") from exc
        if len(data) < n:
            got = "no reply" if not data else f"{len(data)} of {n} bytes"
            raise RoboClawTimeout(self.device, address, command, got)
        return data

    def _checked(self, address: int, command: int, reply: bytes) -> bytes:
        data, ok = split_reply(address, command, reply)
        if not ok:
            got = struct.unpack(">H", reply[-2:])[0]
            raise RoboClawCrcError(
                self.device, address, command, f"reply CRC 0x{got:04X} does not match its data"
            )
        return data

    def _drain_until_quiet(self, address: int, command: int) -> None:
        saved = self._serial.timeout
        try:
            self._serial.timeout = INTER_BYTE_GAP_S
            while self._serial.read(256):
                pass
        except _PORT_ERRORS as exc:
            raise RoboClawPortError(self.device, address, command, f"read failed: {exc}") from exc
        finally:
            self._serial.timeout = saved
