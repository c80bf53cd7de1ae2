"""One packet-serial port (pyserial): exchanges with ACK and CRC checks, bounded retries.

Opens any serial device path: a RoboClaw's USB CDC port (`/dev/ttyACM0`, or the udev name
`/dev/roboclaw_wheels_front`) on the rover, a pseudo-terminal of the SITL bridge in simulation.

Timing. The wire runs in real time even when the control loop runs on simulated time (in
lockstep the simulated clock stands still while the companion waits for a reply), so waiting
for bytes is a wait in wall time bounded per exchange: `reply_timeout_s` for a whole reply and
the manual's 10 ms between bytes (the same rule the controller applies to what it receives;
pyserial's `inter_byte_timeout` is set to it for the blocking reads). After a failed attempt
the port is drained until the line has been quiet for 10 ms, so the controller has discarded
any half packet before the retry (manual, "Packet Timeout"). The injected clock stamps the
last good exchange for health checks.

Overlap. The motor controllers hang off separate USB devices, so a round of exchanges sends on
every port first and then `await_replies` waits on all of them in one `select`, reading each
port's descriptor (pyserial opened and configured it, and keeps it non-blocking) as bytes
arrive: a round costs the slowest port's round trip, and a wake-up per reply rather than a
select and a read per port in turn. Each exchange keeps its own bounds: `reply_timeout_s` for
the whole reply from the start of the wait, the 10 ms gap once its first byte came, and the
retries of `finish`. Replies of variable length (the version text) take pyserial's blocking
read. The wall time of those waits is the operating system's monotonic clock
(`companion.clock.MonotonicClock`), whatever clock the loop runs on.
"""

from __future__ import annotations

import logging
import os
import select
import struct
import termios
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import serial

from companion.clock import Clock, MonotonicClock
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
    "await_replies",
]

log = logging.getLogger(__name__)

_VERSION_MAX_BYTES = 48  # manual, command 21: "returns up to 48 bytes"
# A device gone (USB unplugged, the bridge's pty closed): pyserial raises its own error, the
# OS error, or from tcflush termios.error, which is neither.
_PORT_ERRORS = (serial.SerialException, OSError, termios.error)
_WIRE_CLOCK = MonotonicClock()  # the wire's own time (module doc: it runs in real time)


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
    """A packet sent on a port whose answer has not been read yet.

    An answer of fixed length has `reply_bytes` and `parse` (its checks: CRC, ACK), so
    `await_replies` can read it beside other ports' answers; one of variable length has
    `receive`, a blocking read of the whole of it.
    """

    address: int
    command: int
    frame: bytes
    receive: Callable[[], Any] | None = None
    reply_bytes: int = 0
    parse: Callable[[bytes], Any] | None = None


# The failures a retry can cure; a port error (device gone) is not one of them.
_RETRYABLE = (RoboClawTimeout, RoboClawCrcError, RoboClawNack)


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
        self._fd: int = self._serial.fileno()
        self.last_ok_s: float | None = None
        self._reads: dict[tuple[int, int, int], PendingExchange] = {}
        self.attempts = 0
        self.failures = 0

    def close(self) -> None:
        self._serial.close()
        self._fd = -1  # an exchange after close is a port error, not a write to a reused fd

    def fileno(self) -> int:
        return self._fd

    @property
    def reply_timeout_s(self) -> float:
        return float(self._link.reply_timeout_s)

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

        frame = read_request(address, command)
        result: bytes = self.finish(self._start(PendingExchange(address, command, frame, receive)))
        return result

    # Split exchanges: `start_*` sends the packet, `finish` waits for the answer (retrying
    # as `write`/`read` do). Starting one exchange on each of several ports before finishing
    # any overlaps their round trips, which over USB cost a millisecond or more each.

    def start_write(self, address: int, command: int, payload: bytes = b"") -> PendingExchange:
        def acknowledged(reply: bytes) -> None:
            if reply[0] != ACK:
                raise RoboClawNack(
                    self.device, address, command, f"acknowledged with 0x{reply[0]:02X}, not 0xFF"
                )

        frame = write_frame(address, command, payload)
        return self._start(PendingExchange(address, command, frame, None, 1, acknowledged))

    def start_read(self, address: int, command: int, data_bytes: int) -> PendingExchange:
        # A read's request and checks depend on nothing but these three: built once, the
        # same (immutable) exchange is sent again every tick.
        key = (address, command, data_bytes)
        pending = self._reads.get(key)
        if pending is None:

            def checked(reply: bytes) -> bytes:
                return self._checked(address, command, reply)

            frame = read_request(address, command)
            pending = PendingExchange(address, command, frame, None, data_bytes + 2, checked)
            self._reads[key] = pending
        return self._start(pending)

    def finish(self, pending: PendingExchange) -> Any:
        """The answer to a started exchange, after at most `retries` further attempts."""
        return self.conclude(pending, self._attempt(pending))

    def conclude(self, pending: PendingExchange, outcome: Any) -> Any:
        """The answer to a started exchange whose first attempt gave `outcome` (its result,
        or the error it failed with, as `await_replies` returns them), after at most `retries`
        further attempts; a port error is raised at once."""
        tries = 1 + self._link.retries
        attempt = 1
        if isinstance(outcome, RoboClawPortError):
            raise outcome
        while isinstance(outcome, _RETRYABLE):
            self.failures += 1
            if attempt == tries:
                log.warning("%s (after %d attempts)", outcome, tries)
                raise outcome
            log.debug("%s; attempt %d of %d", outcome, attempt, tries)
            self._drain_until_quiet(pending.address, pending.command)
            attempt += 1
            self.attempts += 1
            self._send(pending.frame, pending.address, pending.command)
            outcome = self._attempt(pending)
        self.last_ok_s = self._clock.now_s()
        return outcome

    def _attempt(self, pending: PendingExchange) -> Any:
        """One wait for the answer: its result, or the error a retry may cure."""
        if pending.receive is None:
            outcome = await_replies([(self, pending)])[0]
            if isinstance(outcome, RoboClawPortError):
                raise outcome
            return outcome
        try:
            return pending.receive()
        except _RETRYABLE as exc:
            return exc

    # ---- pieces -------------------------------------------------------------------------

    def _start(self, pending: PendingExchange) -> PendingExchange:
        self.attempts += 1
        self._send(pending.frame, pending.address, pending.command)
        return pending

    def _send(self, frame: bytes, address: int, command: int) -> None:
        try:
            # pyserial's reset_input_buffer, without its two calls around the flush.
            termios.tcflush(self._fd, termios.TCIFLUSH)
            # No flush (tcdrain) after it: the send is done once the kernel holds the whole
            # frame, and waiting for the line to drain too only delays the start of the
            # reply's wait, thirteen times a tick. pyserial keeps the device non-blocking, so
            # one os.write hands the kernel what fits; pyserial's write (bounded by
            # write_timeout) sends any rest. A frame is a few bytes, so the first write takes
            # it whole, without pyserial's select for writability after it.
            try:
                sent = os.write(self._fd, frame)
            except BlockingIOError:
                sent = 0
            if sent < len(frame):
                self._serial.write(frame[sent:])
        except (*_PORT_ERRORS, ValueError) as exc:  # ValueError: the port closed (fd -1)
            raise RoboClawPortError(self.device, address, command, f"write failed: {exc}") from exc

    def _read(self, n: int, address: int, command: int) -> bytes:
        try:
            data = bytes(self._serial.read(n))
        except _PORT_ERRORS as exc:
            raise RoboClawPortError(self.device, address, command, f"read failed: {exc}") from exc
        if len(data) < n:
            raise self._short(address, command, len(data), n)
        return data

    def _port_error(self, pending: PendingExchange, exc: object) -> RoboClawPortError:
        return RoboClawPortError(
            self.device, pending.address, pending.command, f"read failed: {exc}"
        )

    def _short(self, address: int, command: int, got: int, n: int) -> RoboClawTimeout:
        what = "no reply" if not got else f"{got} of {n} bytes"
        return RoboClawTimeout(self.device, address, command, what)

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


def await_replies(exchanges: Sequence[tuple[PacketSerialPort, PendingExchange]]) -> list[Any]:
    """The first attempt of each exchange (one per port, fixed-length answers), all ports
    waited on in one `select`: per exchange its result, or the `RoboClawError` it failed
    with (timeout, CRC, NACK: `PacketSerialPort.conclude` retries; a device that cannot be
    read: `RoboClawPortError`, which it raises), each port's fate its own.

    Bounds per exchange (module doc): `reply_timeout_s` from the start of the wait for the
    whole answer, and once its first byte came, 10 ms of silence ends it cut short.
    """
    outcomes: list[Any] = [None] * len(exchanges)
    received: list[bytearray] = [bytearray() for _ in exchanges]
    last_byte_s = [0.0] * len(exchanges)
    waiting: dict[int, int] = {}  # descriptor -> index of its exchange
    for i, (port, pending) in enumerate(exchanges):
        if pending.parse is None or pending.reply_bytes <= 0:
            raise ValueError(f"{port.device}: command {pending.command} has no fixed-length reply")
        fd = port.fileno()
        if fd in waiting:
            raise ValueError(f"{port.device}: two exchanges outstanding on one port")
        waiting[fd] = i
    start_s = _WIRE_CLOCK.now_s()
    while waiting:
        now_s = _WIRE_CLOCK.now_s()
        wait_s = float("inf")
        for fd, i in list(waiting.items()):
            port, pending = exchanges[i]
            deadline_s = start_s + port.reply_timeout_s
            if received[i]:
                deadline_s = min(deadline_s, last_byte_s[i] + INTER_BYTE_GAP_S)
            if now_s >= deadline_s:
                del waiting[fd]
                n = pending.reply_bytes
                outcomes[i] = port._short(pending.address, pending.command, len(received[i]), n)
            else:
                wait_s = min(wait_s, deadline_s - now_s)
        if not waiting:
            break
        try:
            ready, _, _ = select.select(list(waiting), [], [], wait_s)
        except (OSError, ValueError) as exc:  # a descriptor closed under the wait
            for i in waiting.values():
                port, pending = exchanges[i]
                outcomes[i] = port._port_error(pending, exc)
            break
        now_s = _WIRE_CLOCK.now_s()
        for fd in ready:
            i = waiting[fd]
            port, pending = exchanges[i]
            buffer = received[i]
            try:
                data = os.read(fd, pending.reply_bytes - len(buffer))
            except (BlockingIOError, InterruptedError):
                continue
            except _PORT_ERRORS as exc:
                del waiting[fd]
                outcomes[i] = port._port_error(pending, exc)
                continue
            if not data:  # Linux: a device gone reads as ready, with nothing in it
                del waiting[fd]
                outcomes[i] = port._port_error(pending, "device gone")
                continue
            buffer += data
            last_byte_s[i] = now_s
            if len(buffer) == pending.reply_bytes:
                del waiting[fd]
                try:
                    outcomes[i] = pending.parse(bytes(buffer))  # type: ignore[misc]
                except (RoboClawCrcError, RoboClawNack) as exc:
                    outcomes[i] = exc
    return outcomes
