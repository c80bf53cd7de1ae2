"""One emulated RoboClaw 2x45: its two channels, registers and replies, in simulated time.

No I/O here: `handle(packet, t_s)` returns the bytes the real controller would send back (or
None: it stays silent on a bad CRC, an unknown command or a fault that silences it), and
`tick(t_s)` applies the serial timeout and the velocity PID. `RoboClawBus` moves the bytes.

Values are kept as they are on the wire (the unit's own M1/M2 sense); the bus applies each
actuator's direction sign on the way in and out.
"""

from __future__ import annotations

import dataclasses
import logging
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from companion.drivers.packet_serial import Cmd, crc16
from companion.params.wiring import SpeedControlParams
from sitl_bridge.roboclaw.framing import Packet

__all__ = [
    "FIRMWARE_VERSION",
    "STATUS_M1_OVERCURRENT_WARNING",
    "STATUS_M2_OVERCURRENT_WARNING",
    "STATUS_MAIN_VOLTAGE_LOW_WARNING",
    "ChannelState",
    "EmulatedRoboClaw",
    "UnitFault",
]

log = logging.getLogger(__name__)

# Reply to command 21 as a USB RoboClaw 2x45A of firmware 4.x words it (manual, command 21).
FIRMWARE_VERSION = "USB Roboclaw 2x45a v4.2.8"

# Command 90 bit masks (RoboClaw Series user manual, "90 - Read Status").
STATUS_M1_OVERCURRENT_WARNING = 0x010000
STATUS_M2_OVERCURRENT_WARNING = 0x020000
STATUS_MAIN_VOLTAGE_LOW_WARNING = 0x080000

_DUTY_FULL = 32767  # manual: duty ±32767 = ±100 %


@dataclass(frozen=True)
class UnitFault:
    """Misbehaviour forced on a unit for fault-injection tests.

    `frames`: how many received packets the fault applies to before it clears itself
    (None: until `clear_faults`). Silent: the unit ignores everything (unplugged, crashed).
    drop_acks: writes are applied but no 0xFF comes back. wrong_ack: writes are answered with
    0x00. corrupt_replies: read replies carry a wrong CRC. status_bits: OR-ed into command 90.
    """

    silent: bool = False
    drop_acks: bool = False
    wrong_ack: bool = False
    corrupt_replies: bool = False
    status_bits: int = 0
    frames: int | None = None


@dataclass
class ChannelState:
    """One motor channel, in wire sense."""

    qpps: int
    duty: float = 0.0  # [-1, 1], what the bridge turns into motor voltage
    speed_mode: bool = False
    target_qpps: float = 0.0  # commanded speed (commands 35-40)
    ramp_qpps: float = 0.0  # target after the acceleration limit
    accel_qpps2: float = 0.0  # 0: no limit
    integral: float = 0.0
    counts: int = 0
    count_offset: int = 0  # set by reset encoders (20)
    speed_cps: int = 0
    current_a: float = 0.0
    current_limit_a: float = 0.0

    def stop(self) -> None:
        self.duty = 0.0
        self.speed_mode = False
        self.target_qpps = self.ramp_qpps = self.integral = 0.0


@dataclass
class EmulatedRoboClaw:
    address: int
    m1: ChannelState
    m2: ChannelState
    speed_control: SpeedControlParams
    battery_v: float = 24.0
    battery_low_v: float = 0.0
    serial_timeout_ds: int = 0  # units of 100 ms; 0 = disabled (factory default)
    last_valid_s: float = 0.0
    last_tick_s: float | None = None
    timed_out: bool = False
    timed_out_at_s: float | None = None  # simulated time the serial timeout last fired
    fault: UnitFault = field(default_factory=UnitFault)
    received: int = 0  # packets addressed to this unit, good or bad

    # ---- receiving ----------------------------------------------------------------------

    def handle(self, packet: Packet, t_s: float) -> bytes | None:
        """The reply to one packet addressed to this unit, or None for silence.

        The reply's CRC covers the address as sent: over USB a unit answers any address.
        """
        command, payload = packet.command, packet.payload
        self.received += 1
        fault = self.fault
        if fault.frames is not None:
            left = fault.frames - 1
            self.fault = UnitFault() if left <= 0 else _with_frames(fault, left)
        if fault.silent:
            return None
        if packet.is_write and not packet.crc_ok:
            log.debug("unit 0x%02X: bad CRC on command %d, no reply", self.address, command)
            return None
        self.last_valid_s = t_s
        self.timed_out = False
        if packet.is_write:
            writer = _WRITERS.get(command)
            if writer is not None:
                writer(self, payload)
            if fault.drop_acks:
                return None
            return b"\x00" if fault.wrong_ack else b"\xff"
        reader = _READERS.get(command)
        if reader is None:
            return None
        reply = _reply_frame(packet.address, command, reader(self))
        if fault.corrupt_replies:
            reply = reply[:-1] + bytes((reply[-1] ^ 0x5A,))
        return reply

    def status_bits(self) -> int:
        bits = self.fault.status_bits
        for ch, bit in (
            (self.m1, STATUS_M1_OVERCURRENT_WARNING),
            (self.m2, STATUS_M2_OVERCURRENT_WARNING),
        ):
            # The controller flags over-current while it is limiting the channel's current.
            if ch.current_limit_a > 0.0 and abs(ch.current_a) >= 0.999 * ch.current_limit_a:
                bits |= bit
        if self.battery_v < self.battery_low_v:
            bits |= STATUS_MAIN_VOLTAGE_LOW_WARNING
        return bits

    # ---- time ---------------------------------------------------------------------------

    def tick(self, t_s: float) -> None:
        """Advance to simulated time `t_s`: serial timeout, then the velocity PID."""
        dt_s = 0.0 if self.last_tick_s is None else max(0.0, t_s - self.last_tick_s)
        self.last_tick_s = t_s
        timeout_s = self.serial_timeout_ds / 10.0
        if timeout_s > 0.0 and not self.timed_out and t_s - self.last_valid_s > timeout_s:
            # Manual, command 14: no valid packet within the timeout stops both motors.
            log.info("unit 0x%02X: serial timeout %.1f s, motors stopped", self.address, timeout_s)
            self.m1.stop()
            self.m2.stop()
            self.timed_out = True
            self.timed_out_at_s = t_s
        for ch in (self.m1, self.m2):
            if ch.speed_mode:
                self._speed_step(ch, dt_s)

    def _speed_step(self, ch: ChannelState, dt_s: float) -> None:
        if ch.accel_qpps2 > 0.0:
            step = ch.accel_qpps2 * dt_s
            ch.ramp_qpps += max(-step, min(step, ch.target_qpps - ch.ramp_qpps))
        else:
            ch.ramp_qpps = ch.target_qpps
        pid = self.speed_control
        error = (ch.ramp_qpps - ch.speed_cps) / ch.qpps
        feedforward = ch.ramp_qpps / ch.qpps
        unclamped = feedforward + pid.kp * error + pid.ki * ch.integral
        # Conditional integration: hold the integral while the output is saturated.
        if abs(unclamped) < 1.0 or unclamped * error < 0.0:
            ch.integral += error * dt_s
        ch.duty = max(-1.0, min(1.0, feedforward + pid.kp * error + pid.ki * ch.integral))


# ---- the wire layouts, built once --------------------------------------------------------

_ENCODER = struct.Struct(">IB")
_SPEED = struct.Struct(">iB")
_U8 = struct.Struct(">B")
_U16 = struct.Struct(">H")
_U32 = struct.Struct(">I")
_S16 = struct.Struct(">h")
_S16X2 = struct.Struct(">hh")
_S32 = struct.Struct(">i")
_S32X2 = struct.Struct(">ii")
_U32X2 = struct.Struct(">II")
_ACCEL_S32X2 = struct.Struct(">Iii")
_VERSION_DATA = FIRMWARE_VERSION.encode("ascii") + b"\n\x00"
# CRC16 of each (address, command) a reply was asked with: every reply's CRC starts from it.
_REPLY_CRC_SEED: dict[int, int] = {}


def _reply_frame(address: int, command: int, data: bytes) -> bytes:
    """`companion.drivers.packet_serial.reply_frame`, its address-and-command CRC computed once
    per pair (the CRC runs on from it over the data)."""
    key = (address << 8) | command
    seed = _REPLY_CRC_SEED.get(key)
    if seed is None:
        seed = _REPLY_CRC_SEED[key] = crc16(bytes((address, command)))
    return data + _U16.pack(crc16(data, seed))


def _encoder(ch: ChannelState) -> bytes:
    return _ENCODER.pack(_u32(ch.counts - ch.count_offset), _encoder_status(ch))


def _speed(ch: ChannelState) -> bytes:
    return _SPEED.pack(_s32(ch.speed_cps), 1 if ch.speed_cps < 0 else 0)


def _battery(u: EmulatedRoboClaw) -> bytes:
    return _U16.pack(max(0, min(0xFFFF, round(u.battery_v * 10.0))))


def _currents(u: EmulatedRoboClaw) -> bytes:
    return _S16X2.pack(_s16(u.m1.current_a * 100.0), _s16(u.m2.current_a * 100.0))


def _encoders(u: EmulatedRoboClaw) -> bytes:
    m1, m2 = u.m1, u.m2
    return _U32X2.pack(_u32(m1.counts - m1.count_offset), _u32(m2.counts - m2.count_offset))


# Command -> the data of its reply (RoboClaw Series user manual, one entry per read command).
_READERS: dict[int, Callable[[EmulatedRoboClaw], bytes]] = {
    Cmd.READ_SERIAL_TIMEOUT: lambda u: _U8.pack(u.serial_timeout_ds),
    Cmd.READ_ENCODER_M1: lambda u: _encoder(u.m1),
    Cmd.READ_ENCODER_M2: lambda u: _encoder(u.m2),
    Cmd.READ_SPEED_M1: lambda u: _speed(u.m1),
    Cmd.READ_SPEED_M2: lambda u: _speed(u.m2),
    Cmd.READ_VERSION: lambda u: _VERSION_DATA,
    Cmd.READ_MAIN_BATTERY: _battery,
    Cmd.READ_CURRENTS: _currents,
    Cmd.READ_ENCODERS: _encoders,
    Cmd.READ_STATUS: lambda u: _U32.pack(u.status_bits() & 0xFFFFFFFF),
    Cmd.READ_AVERAGE_SPEEDS: lambda u: _S32X2.pack(_s32(u.m1.speed_cps), _s32(u.m2.speed_cps)),
}


def _set_duty(ch: ChannelState, duty: int) -> None:
    ch.speed_mode = False
    ch.duty = max(-1.0, min(1.0, duty / _DUTY_FULL))


def _set_speed(ch: ChannelState, speed_qpps: int, accel_qpps2: int) -> None:
    if not ch.speed_mode:
        ch.ramp_qpps = float(ch.speed_cps)
        ch.integral = 0.0
    ch.speed_mode = True
    ch.target_qpps = float(speed_qpps)
    ch.accel_qpps2 = float(accel_qpps2)


def _reset_encoders(u: EmulatedRoboClaw) -> None:
    for ch in (u.m1, u.m2):
        ch.count_offset = ch.counts


def _duty_m1m2(u: EmulatedRoboClaw, payload: bytes) -> None:
    d1, d2 = _S16X2.unpack(payload)
    _set_duty(u.m1, d1)
    _set_duty(u.m2, d2)


def _speed_m1m2(u: EmulatedRoboClaw, payload: bytes) -> None:
    s1, s2 = _S32X2.unpack(payload)
    _set_speed(u.m1, s1, 0)
    _set_speed(u.m2, s2, 0)


def _speed_accel_m1m2(u: EmulatedRoboClaw, payload: bytes) -> None:
    accel, s1, s2 = _ACCEL_S32X2.unpack(payload)
    _set_speed(u.m1, s1, accel)
    _set_speed(u.m2, s2, accel)


def _set_serial_timeout(u: EmulatedRoboClaw, payload: bytes) -> None:
    u.serial_timeout_ds = payload[0]


# Command -> what its payload does to the unit (the lengths are WRITE_PAYLOAD_BYTES').
_WRITERS: dict[int, Callable[[EmulatedRoboClaw, bytes], None]] = {
    Cmd.SET_SERIAL_TIMEOUT: _set_serial_timeout,
    Cmd.RESET_ENCODERS: lambda u, _: _reset_encoders(u),
    Cmd.DUTY_M1: lambda u, p: _set_duty(u.m1, _S16.unpack(p)[0]),
    Cmd.DUTY_M2: lambda u, p: _set_duty(u.m2, _S16.unpack(p)[0]),
    Cmd.DUTY_M1M2: _duty_m1m2,
    Cmd.SPEED_M1: lambda u, p: _set_speed(u.m1, _S32.unpack(p)[0], 0),
    Cmd.SPEED_M2: lambda u, p: _set_speed(u.m2, _S32.unpack(p)[0], 0),
    Cmd.SPEED_M1M2: _speed_m1m2,
    Cmd.SPEED_ACCEL_M1M2: _speed_accel_m1m2,
}


def _with_frames(fault: UnitFault, frames: int) -> UnitFault:
    return dataclasses.replace(fault, frames=frames)


def _u32(value: int) -> int:
    return value & 0xFFFFFFFF


def _s32(value: int) -> int:
    return max(-(2**31), min(2**31 - 1, value))


def _s16(value: float) -> int:
    return max(-(2**15), min(2**15 - 1, round(value)))


def _encoder_status(ch: ChannelState) -> int:
    # Status byte of commands 16/17: bit0 underflow, bit1 direction (backward), bit2 overflow.
    counts = ch.counts - ch.count_offset
    bits = 0x02 if ch.speed_cps < 0 else 0x00
    if counts < 0:
        bits |= 0x01
    if counts > 0xFFFFFFFF:
        bits |= 0x04
    return bits
