"""Basicmicro packet serial: framing, CRC16 and the command table, shared by driver and emulator.

The wire, as the RoboClaw user manual ("Packet Serial", "Advanced Packet Serial") states it
(SPEC §13):

- A write is `[address][command][data...][CRC16 hi][CRC16 lo]`; the controller answers a
  valid write with the single byte 0xFF and an invalid one (bad CRC, unknown command) with
  nothing at all.
- A read is `[address][command]` with no CRC; the controller answers `[data...][CRC16 hi]
  [CRC16 lo]`, the CRC covering the address and command that were sent plus the data.
- CRC16 is the XModem variant: polynomial 0x1021, initial value 0, MSB first, no reflection,
  no final XOR (the manual's C routine `crc16(packet, nBytes)`).
- Multi-byte values are big-endian. A gap over 10 ms between bytes of one packet makes the
  controller discard the packet.

The knee-sensor board (`companion.drivers.knee_sensors`) speaks the same framing at its own
address, so this module is not RoboClaw-specific beyond the command numbers.
"""

from __future__ import annotations

import binascii
import struct
from enum import IntEnum

__all__ = [
    "ACK",
    "ADDRESS_MAX",
    "ADDRESS_MIN",
    "INTER_BYTE_GAP_S",
    "WRITE_PAYLOAD_BYTES",
    "Cmd",
    "PacketError",
    "crc16",
    "read_request",
    "reply_frame",
    "split_reply",
    "write_frame",
]

ACK = 0xFF
ADDRESS_MIN = 0x80
ADDRESS_MAX = 0x87
# RoboClaw manual, "Packet Timeout": a gap longer than 10 ms inside a packet discards it.
INTER_BYTE_GAP_S = 0.010


class PacketError(ValueError):
    """A frame that cannot be built or taken apart (wrong length, value out of its field)."""


class Cmd(IntEnum):
    """Command numbers of the RoboClaw manual used by this project."""

    SET_SERIAL_TIMEOUT = 14
    READ_SERIAL_TIMEOUT = 15
    READ_ENCODER_M1 = 16
    READ_ENCODER_M2 = 17
    READ_SPEED_M1 = 18
    READ_SPEED_M2 = 19
    RESET_ENCODERS = 20
    READ_VERSION = 21
    READ_MAIN_BATTERY = 24
    DUTY_M1 = 32
    DUTY_M2 = 33
    DUTY_M1M2 = 34
    SPEED_M1 = 35
    SPEED_M2 = 36
    SPEED_M1M2 = 37
    SPEED_ACCEL_M1M2 = 40
    READ_CURRENTS = 49
    READ_ENCODERS = 78
    READ_STATUS = 90
    READ_AVERAGE_SPEEDS = 108


# Data bytes carried by each write command (between command byte and CRC). Reads carry none.
WRITE_PAYLOAD_BYTES: dict[int, int] = {
    Cmd.SET_SERIAL_TIMEOUT: 1,
    Cmd.RESET_ENCODERS: 0,
    Cmd.DUTY_M1: 2,
    Cmd.DUTY_M2: 2,
    Cmd.DUTY_M1M2: 4,
    Cmd.SPEED_M1: 4,
    Cmd.SPEED_M2: 4,
    Cmd.SPEED_M1M2: 8,
    Cmd.SPEED_ACCEL_M1M2: 12,
}


def _crc16_bitwise(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC16/XModem, the manual's routine bit by bit: what `crc16` must equal."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """CRC16/XModem of `data`, continuing from `crc` (poly 0x1021, seed 0, MSB first, no
    reflection): the standard library's `binascii.crc_hqx` is exactly this CRC, in C (13
    packets a tick are CRC'd on the way out and back)."""
    return binascii.crc_hqx(data, crc)


def _check_address(address: int) -> None:
    if not 0 <= address <= 0xFF:
        raise PacketError(f"address {address} is not a byte")


def write_frame(address: int, command: int, payload: bytes = b"") -> bytes:
    """A complete write packet: address, command, payload and its CRC."""
    _check_address(address)
    expected = WRITE_PAYLOAD_BYTES.get(command)
    if expected is not None and expected != len(payload):
        raise PacketError(f"command {command} carries {expected} data bytes, {len(payload)} given")
    body = bytes((address, command)) + payload
    return body + struct.pack(">H", crc16(body))


def read_request(address: int, command: int) -> bytes:
    """A read request: address and command only (the manual's `Send: [Address, cmd]`)."""
    _check_address(address)
    return bytes((address, command))


def reply_frame(address: int, command: int, data: bytes) -> bytes:
    """A read reply as the controller sends it: data plus CRC over address, command, data."""
    crc = crc16(bytes((address, command)) + data)
    return data + struct.pack(">H", crc)


def split_reply(address: int, command: int, reply: bytes) -> tuple[bytes, bool]:
    """(data, crc_ok) of a read reply that includes its two CRC bytes."""
    if len(reply) < 2:
        raise PacketError(f"reply of {len(reply)} bytes has no CRC")
    data, received = reply[:-2], struct.unpack(">H", reply[-2:])[0]
    return data, crc16(bytes((address, command)) + data) == received
