"""Receive side of packet serial, as the controller sees it: bytes in, whole packets out.

The controller knows each command's length from the command byte: a read is two bytes, a write
is two bytes, its data and two CRC bytes. A gap over 10 ms between two bytes of one packet
discards what was received (manual, "Packet Timeout"); an unknown command discards the packet
too (the real controller waits for bytes that never make sense and drops them on the gap).
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass

from companion.drivers.packet_serial import INTER_BYTE_GAP_S, crc16

__all__ = ["Packet", "PacketReceiver"]

_CRC = struct.Struct(">H")


log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Packet:
    address: int
    command: int
    payload: bytes
    is_write: bool
    crc_ok: bool  # always True for reads, which carry no CRC


class PacketReceiver:
    """Reassembles packets from bytes stamped with their arrival time on the wire."""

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
        self._buf = bytearray()
        self._last_byte_s: float | None = None
        self.discarded = 0  # packets thrown away (gap, unknown command, stray bytes)

    def feed(self, data: bytes, arrival_s: float) -> list[Packet]:
        """Add bytes that arrived at `arrival_s`; return every packet they complete."""
        if (
            self._buf
            and self._last_byte_s is not None
            and arrival_s - self._last_byte_s > self._gap_s
        ):
            log.debug(
                "inter-byte gap %.1f ms: packet discarded", 1e3 * (arrival_s - self._last_byte_s)
            )
            self._buf.clear()
            self.discarded += 1
        if data:
            self._last_byte_s = arrival_s
        self._buf.extend(data)
        return self._drain()

    def _drain(self) -> list[Packet]:
        out: list[Packet] = []
        while len(self._buf) >= 2:
            address, command = self._buf[0], self._buf[1]
            if not self._accepts(address):
                # Not a packet for any unit here: skip the stray byte and resynchronise.
                del self._buf[0]
                self.discarded += 1
                continue
            if command in self._reads:
                out.append(Packet(address, command, b"", False, True))
                del self._buf[:2]
                continue
            length = self._writes.get(command)
            if length is None:
                self._buf.clear()
                self.discarded += 1
                break
            total = 2 + length + 2
            if len(self._buf) < total:
                break
            body = bytes(self._buf[: 2 + length])
            (received,) = _CRC.unpack_from(self._buf, 2 + length)
            crc_ok = crc16(body) == received
            out.append(Packet(address, command, body[2:], True, crc_ok))
            del self._buf[:total]
        return out
