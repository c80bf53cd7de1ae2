"""Receive side of packet serial, as the controller sees it: bytes in, whole packets out.

The controller knows each command's length from the command byte: a read is two bytes, a write
is two bytes, its data and two CRC bytes. A gap over 10 ms between two bytes of one packet
discards what was received (manual, "Packet Timeout"); an unknown command discards the packet
too (the real controller waits for bytes that never make sense and drops them on the gap).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass

from companion.drivers.packet_serial import INTER_BYTE_GAP_S, crc16

__all__ = ["Packet", "PacketReceiver"]


log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Packet:
    address: int
    command: int
    payload: bytes
    is_write: bool
    crc_ok: bool  # always True for reads, which carry no CRC


class PacketReceiver:
    """Reassembles packets from bytes stamped with their arrival time on the wire.

    Bytes are parsed where they lie (one slice per write packet, no byte-by-byte deletes);
    only the tail of an incomplete packet is kept for the next read."""

    def __init__(
        self,
        accepts_address: Callable[[int], bool],
        reads: Collection[int],
        writes: Mapping[int, int],
        gap_s: float = INTER_BYTE_GAP_S,
    ) -> None:
        self._accepts = accepts_address
        self._reads = frozenset(reads)
        self._writes = dict(writes)
        self._gap_s = gap_s
        self._tail = b""  # the start of a packet not yet complete
        self._last_byte_s = 0.0
        self.discarded = 0  # packets thrown away (gap, unknown command, stray bytes)

    def feed(self, data: bytes, arrival_s: float) -> list[Packet]:
        """Add bytes that arrived at `arrival_s`; return every packet they complete."""
        if self._tail and arrival_s - self._last_byte_s > self._gap_s:
            if log.isEnabledFor(logging.DEBUG):
                gap_ms = 1e3 * (arrival_s - self._last_byte_s)
                log.debug("inter-byte gap %.1f ms: packet discarded", gap_ms)
            self._tail = b""
            self.discarded += 1
        if not data:
            return []
        self._last_byte_s = arrival_s
        buf = self._tail + data if self._tail else data
        out: list[Packet] = []
        accepts, reads, writes = self._accepts, self._reads, self._writes
        n, i = len(buf), 0
        while n - i >= 2:
            address, command = buf[i], buf[i + 1]
            if not accepts(address):
                # Not a packet for any unit here: skip the stray byte and resynchronise.
                i += 1
                self.discarded += 1
                continue
            if command in reads:
                out.append(Packet(address, command, b"", False, True))
                i += 2
                continue
            length = writes.get(command)
            if length is None:
                i = n  # everything received is dropped
                self.discarded += 1
                break
            body_end = i + 2 + length
            if body_end + 2 > n:
                break
            body = buf[i:body_end]
            received = (buf[body_end] << 8) | buf[body_end + 1]  # CRC big-endian
            crc_ok = crc16(body) == received
            out.append(Packet(address, command, body[2:], True, crc_ok))
            i = body_end + 2
        self._tail = bytes(buf[i:]) if i < n else b""
        return out
