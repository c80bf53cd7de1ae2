"""Packet-serial codec: CRC16 and frames against the manufacturer's definitions.

Sources of the vectors:
- RoboClaw Series user manual (Basicmicro), "CRC16 Checksum Calculation": the C routine
  `crc16(packet, nBytes)` (poly 0x1021, seed 0, MSB first), and "CRC16 Checksum Calculation
  for Received data": a reply's CRC covers the sent address and command plus the reply data.
- The manual's own example packets: command 21's reply `["RoboClaw 10.2A v4.1.11",10,0]`,
  command 24's "300 = 30v", and Basicmicro's Python library docstring `DutyM1(0x80, 16384)`
  ("half speed forward").
- Basicmicro's Python library (`basicmicro/utils.py`, `initialize_crc_table(0x1021)` and
  `Basicmicro.crc_update`): its table-driven CRC, re-stated below, must agree with ours.
- The CRC-16/XMODEM catalogue check value (RevEng catalogue): "123456789" -> 0x31C3; Python's
  own `binascii.crc_hqx(data, 0)` is the same CRC and gave the frame CRCs written here.
"""

from __future__ import annotations

import binascii
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.clock import ManualClock
from companion.drivers.packet_serial import (
    WRITE_PAYLOAD_BYTES,
    Cmd,
    PacketError,
    crc16,
    read_request,
    reply_frame,
    split_reply,
    write_frame,
)
from sitl_bridge.roboclaw.framing import PacketReceiver


def _basicmicro_table_crc(data: bytes) -> int:
    """Basicmicro's library algorithm: a 256-entry table for poly 0x1021, seed 0."""
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        table.append(crc)
    crc = 0
    for byte in data:
        crc = ((crc << 8) ^ table[(crc >> 8) ^ byte]) & 0xFFFF
    return crc


def test_crc_catalogue_check_value() -> None:
    assert crc16(b"123456789") == 0x31C3


def test_crc_matches_basicmicro_table_and_stdlib_on_random_packets() -> None:
    rng = random.Random(20190731)
    for _ in range(500):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60)))
        assert crc16(data) == _basicmicro_table_crc(data) == binascii.crc_hqx(data, 0)


def test_crc_continues_over_chunks() -> None:
    assert crc16(b"56789", crc16(b"1234")) == crc16(b"123456789")


def test_duty_m1_half_forward_frame() -> None:
    # DutyM1(0x80, 16384): [0x80, 32, 0x40, 0x00, CRC hi, CRC lo]
    assert write_frame(0x80, Cmd.DUTY_M1, b"\x40\x00") == bytes.fromhex("80 20 40 00 56 32")


def test_set_serial_timeout_half_second_frame() -> None:
    # Command 14 with 5 x 100 ms.
    assert write_frame(0x80, Cmd.SET_SERIAL_TIMEOUT, b"\x05") == bytes.fromhex("800e0548f0")


def test_reset_encoders_frame_has_no_data() -> None:
    assert write_frame(0x80, Cmd.RESET_ENCODERS) == bytes.fromhex("8014492d")


def test_read_request_carries_no_crc() -> None:
    assert read_request(0x80, Cmd.READ_VERSION) == b"\x80\x15"


def test_version_reply_crc_covers_address_and_command() -> None:
    data = b"RoboClaw 10.2A v4.1.11\n\x00"
    reply = reply_frame(0x80, Cmd.READ_VERSION, data)
    assert reply == data + b"\x3a\xd5"
    assert split_reply(0x80, Cmd.READ_VERSION, reply) == (data, True)
    # The same bytes are wrong for another address: the CRC binds the reply to the request.
    assert split_reply(0x81, Cmd.READ_VERSION, reply)[1] is False


def test_main_battery_30v_reply() -> None:
    assert reply_frame(0x80, Cmd.READ_MAIN_BATTERY, b"\x01\x2c") == bytes.fromhex("012ce125")


def test_write_frame_refuses_wrong_payload_length() -> None:
    with pytest.raises(PacketError, match="command 34 carries 4 data bytes, 2 given"):
        write_frame(0x80, Cmd.DUTY_M1M2, b"\x00\x00")


def test_every_write_command_has_a_length() -> None:
    writes = {14, 20, 32, 33, 34, 35, 36, 37, 40}
    assert set(WRITE_PAYLOAD_BYTES) == writes


def _receiver() -> PacketReceiver:
    reads = [c for c in Cmd if c not in WRITE_PAYLOAD_BYTES]
    return PacketReceiver(lambda a: 0x80 <= a <= 0x87, reads, WRITE_PAYLOAD_BYTES)


def test_receiver_splits_back_to_back_packets() -> None:
    rx = _receiver()
    stream = write_frame(0x80, Cmd.DUTY_M1M2, b"\x10\x00\xf0\x00") + read_request(0x80, 78)
    packets = rx.feed(stream, 0.0)
    assert [(p.command, p.is_write, p.crc_ok) for p in packets] == [
        (34, True, True),
        (78, False, True),
    ]
    assert packets[0].payload == b"\x10\x00\xf0\x00"


def test_receiver_flags_bad_crc() -> None:
    frame = bytearray(write_frame(0x80, Cmd.DUTY_M1, b"\x40\x00"))
    frame[-1] ^= 0x01
    (packet,) = _receiver().feed(bytes(frame), 0.0)
    assert packet.crc_ok is False


def test_receiver_discards_packet_after_inter_byte_gap() -> None:
    clock = ManualClock()
    rx = _receiver()
    frame = write_frame(0x80, Cmd.DUTY_M1, b"\x40\x00")
    assert rx.feed(frame[:3], clock.now_s()) == []
    clock.advance(0.011)  # manual: more than 10 ms between bytes discards the packet
    assert rx.feed(frame[3:], clock.now_s()) == []
    assert rx.discarded >= 1
    # A whole packet afterwards is received normally.
    assert len(rx.feed(frame, clock.now_s())) == 1


def test_receiver_keeps_packet_within_gap() -> None:
    clock = ManualClock()
    rx = _receiver()
    frame = write_frame(0x80, Cmd.DUTY_M1, b"\x40\x00")
    rx.feed(frame[:2], clock.now_s())
    clock.advance(0.009)
    assert len(rx.feed(frame[2:], clock.now_s())) == 1


def test_receiver_drops_unknown_command() -> None:
    rx = _receiver()
    assert rx.feed(b"\x80\x63\x01\x02", 0.0) == []
    assert len(rx.feed(read_request(0x80, Cmd.READ_STATUS), 0.0)) == 1


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.sampled_from([Cmd.DUTY_M1M2, Cmd.SPEED_ACCEL_M1M2, Cmd.READ_ENCODERS, Cmd.READ_VERSION]),
        min_size=1,
        max_size=8,
    ),
    st.lists(st.integers(min_value=1, max_value=7), min_size=1, max_size=40),
    st.randoms(use_true_random=False),
)
def test_receiver_reassembles_any_split_of_a_stream(
    commands: list[int], cuts: list[int], rnd: random.Random
) -> None:
    """However the bytes are chunked (within the gap), the same packets come out in order."""
    frames = []
    for command in commands:
        if command in WRITE_PAYLOAD_BYTES:
            payload = bytes(rnd.randrange(256) for _ in range(WRITE_PAYLOAD_BYTES[command]))
            frames.append((command, payload, write_frame(0x80, command, payload)))
        else:
            frames.append((command, b"", read_request(0x80, command)))
    stream = b"".join(f[2] for f in frames)
    rx = _receiver()
    packets = []
    position, k = 0, 0
    while position < len(stream):
        size = cuts[k % len(cuts)]
        packets += rx.feed(stream[position : position + size], 0.001 * k)
        position += size
        k += 1
    assert [(p.command, p.payload, p.crc_ok) for p in packets] == [
        (c, d, True) for c, d, _ in frames
    ]
