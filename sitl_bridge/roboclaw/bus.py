"""The RoboClaw units and the knee-sensor board of the rover, on pseudo-terminals (contract 4).

One pty per serial port of `params/wiring.yaml`, as one USB device per port on the rover; the
companion opens the pty's slave path exactly as it opens `/dev/roboclaw_wheels_front`. The
bridge calls `serve(t_s)` whenever a pty is readable (and once per physics tick): it answers
every complete packet as the real controller would and then applies each unit's serial timeout
and velocity PID at simulated time `t_s`.

Two clocks: bytes are stamped with the injected `clock` when they are read from the pty, for
the 10 ms inter-byte rule (a property of the serial line, so the bridge passes a monotonic
clock; tests pass a manual one); the serial timeout runs on `t_s`, simulated time, so a dead
or stalled companion stops the motors after the same simulated interval at any speed of the
simulation.

A port with a single unit answers any address 0x80-0x87, as a RoboClaw on USB does (manual,
"Address": each USB connection is already unique); units sharing a port answer their own.
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import tty
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

from companion.clock import Clock
from companion.drivers.knee_sensors import CMD_READ_POTS
from companion.drivers.packet_serial import ADDRESS_MAX, ADDRESS_MIN, WRITE_PAYLOAD_BYTES, Cmd
from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from companion.params.wiring import Actuator, ActuatorKind, Channel, WiringParams
from sitl_bridge.roboclaw.framing import Packet, PacketReceiver
from sitl_bridge.roboclaw.knee_board import EmulatedKneeBoard
from sitl_bridge.roboclaw.unit import ChannelState, EmulatedRoboClaw, UnitFault

__all__ = ["RoboClawBus", "UnitFault"]

log = logging.getLogger(__name__)

_READS = frozenset(c for c in Cmd if c not in WRITE_PAYLOAD_BYTES)
_READ_BYTES = 4096  # per read of a pty: a tick's traffic on one port is a few dozen bytes


@dataclass
class _Pty:
    name: str
    master_fd: int
    slave_fd: int  # held open so the master never sees a hang-up between client sessions
    path: str
    receiver: PacketReceiver
    answer: Callable[[Packet, float], bytes | None]  # the reply of the unit or board addressed


class RoboClawBus:
    def __init__(self, wiring: WiringParams, vehicle: VehicleParams, clock: Clock) -> None:
        self._wiring = wiring
        self._clock = clock
        self._units: dict[str, dict[int, EmulatedRoboClaw]] = {}
        for port, addresses in wiring.units().items():
            self._units[port] = {a: self._new_unit(a, port, vehicle) for a in addresses}
        self._knees = EmulatedKneeBoard(wiring.knee_sensors)
        self._ptys: dict[str, _Pty] = {}
        self._channels: dict[Actuator, tuple[ChannelState, int]] = {}
        try:
            for port in self._units:
                self._ptys[port] = self._open_pty(
                    port, self._unit_receiver(port), self._unit_answer(port)
                )
            knee_port = wiring.knee_sensors.port
            knee_address = wiring.knee_sensors.address
            self._ptys[knee_port] = self._open_pty(
                knee_port,
                PacketReceiver(lambda a: a == knee_address, {CMD_READ_POTS}, {}),
                lambda packet, _t_s: self._knees.handle(packet.command),
            )
        except OSError:
            self.close()
            raise
        self._by_fd = {p.master_fd: p for p in self._ptys.values()}
        self._all_units = [u for units in self._units.values() for u in units.values()]
        # The units' clocks need a tick only when something they run on has moved: simulated
        # time, a packet, the plant's feedback (`tick` again at the same inputs changes nothing).
        self._ticked_s: float | None = None
        self._feedback_moved = True
        for name, p in self._ptys.items():
            log.info("%s on %s", name, p.path)

    def _new_unit(self, address: int, port: str, vehicle: VehicleParams) -> EmulatedRoboClaw:
        speed = self._wiring.speed_control
        channels: dict[Channel, ChannelState] = {}
        for channel in Channel:
            actuator = self._actuator_at(port, address, channel)
            is_leg = actuator is not None and actuator.kind is ActuatorKind.LEG
            motor = vehicle.leg_motor if is_leg else vehicle.wheel_motor
            qpps = speed.leg_qpps if is_leg else speed.wheel_qpps
            channels[channel] = ChannelState(qpps=qpps, current_limit_a=motor.current_limit_a)
        return EmulatedRoboClaw(
            address=address,
            m1=channels[Channel.M1],
            m2=channels[Channel.M2],
            speed_control=speed,
            battery_v=vehicle.battery.voltage_full_v,
            # Main-battery low warning at the pack's empty voltage (the unit's own setting,
            # command 57, would be set to it on the rover).
            battery_low_v=vehicle.battery.voltage_empty_v,
        )

    def _actuator_at(self, port: str, address: int, channel: Channel) -> Actuator | None:
        for actuator, w in self._wiring.actuators.items():
            if (w.port, w.address, w.channel) == (port, address, channel):
                return actuator
        return None

    def _unit_receiver(self, port: str) -> PacketReceiver:
        units = self._units[port]
        single = len(units) == 1

        def accepts(address: int) -> bool:
            if single:
                return ADDRESS_MIN <= address <= ADDRESS_MAX
            return address in units

        return PacketReceiver(accepts, _READS, WRITE_PAYLOAD_BYTES)

    def _unit_answer(self, port: str) -> Callable[[Packet, float], bytes | None]:
        units = self._units[port]
        first = next(iter(units.values()))

        def answer(packet: Packet, t_s: float) -> bytes | None:
            return (units.get(packet.address) or first).handle(packet, t_s)

        return answer

    @staticmethod
    def _open_pty(
        name: str, receiver: PacketReceiver, answer: Callable[[Packet, float], bytes | None]
    ) -> _Pty:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        return _Pty(name, master, slave, os.ttyname(slave), receiver, answer)

    # ---- the bridge's side --------------------------------------------------------------

    def ports(self) -> dict[str, str]:
        """Port name -> pty path the companion opens."""
        return {name: p.path for name, p in self._ptys.items()}

    def write_ports_file(self, path: str | Path) -> None:
        """Write `{"ports": {name: pty path}}` for the companion's `--ports-file`."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps({"ports": self.ports()}, indent=2) + "\n", encoding="utf-8")
        tmp.replace(path)  # atomic: a companion polling for the file never reads half of it

    def fds(self) -> list[int]:
        return list(self._by_fd)

    def serve(self, t_s: float, readable: Collection[int] | None = None) -> None:
        """Answer every complete packet waiting, then advance the units to `t_s`.

        `readable`: the descriptors a select found readable (others may be among them), when
        the caller has just selected on `fds()`; only those ptys are read, once each."""
        by_fd = self._by_fd
        arrival_s: float | None = None
        answered = False
        for fd in by_fd if readable is None else readable:
            p = by_fd.get(fd)
            if p is None:
                continue
            data = self._drain(p)
            if not data:
                continue
            if arrival_s is None:
                arrival_s = self._clock.now_s()  # one stamp for the pass: read microseconds apart
            packets = p.receiver.feed(data, arrival_s)
            if not packets:
                continue
            answered = True
            if len(packets) == 1:  # the driver's way: one request, its reply awaited
                reply = p.answer(packets[0], t_s)
            else:
                reply = b"".join(r for r in (p.answer(packet, t_s) for packet in packets) if r)
            if reply:
                self._write(p, reply)
        if answered or self._feedback_moved or t_s != self._ticked_s:
            for unit in self._all_units:
                unit.tick(t_s)
            self._ticked_s = t_s
            self._feedback_moved = False

    @staticmethod
    def _drain(p: _Pty) -> bytes:
        """Everything waiting on the pty. One read takes it all unless it fills the buffer:
        a short read means the pty is empty, so no second system call is made to hear so."""
        chunks = []
        while True:
            try:
                chunk = os.read(p.master_fd, _READ_BYTES)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno == errno.EIO:  # no client has the slave open
                    break
                raise
            chunks.append(chunk)
            if len(chunk) < _READ_BYTES:
                break
        return chunks[0] if len(chunks) == 1 else b"".join(chunks)

    @staticmethod
    def _write(p: _Pty, data: bytes) -> None:
        try:
            os.write(p.master_fd, data)
        except BlockingIOError:
            log.warning("%s: pty full, reply of %d bytes dropped", p.name, len(data))

    # ---- plant <-> controller -----------------------------------------------------------

    def _channel(self, actuator: Actuator) -> tuple[ChannelState, int]:
        channel = self._channels.get(actuator)
        if channel is None:
            w = self._wiring.actuators[actuator]
            unit = self._units[w.port][w.address]
            channel = (unit.m1 if w.channel is Channel.M1 else unit.m2), w.direction
            self._channels[actuator] = channel  # asked every tick for every motor
        return channel

    def duty(self, actuator: Actuator) -> float:
        """The actuator's duty in [-1, 1], in its own positive sense (0 after a timeout)."""
        ch, direction = self._channel(actuator)
        return direction * ch.duty

    def set_feedback(
        self,
        actuator: Actuator,
        position_counts: float,
        speed_counts_per_s: float,
        current_a: float,
    ) -> None:
        """Encoder position, speed and motor current from the plant, in the actuator's sense.

        Counts may come as floats (angle x counts per radian); the registers hold integers.
        """
        ch, direction = self._channel(actuator)
        self._feedback_moved = True
        ch.counts = direction * round(position_counts)
        ch.speed_cps = direction * round(speed_counts_per_s)
        ch.current_a = direction * float(current_a)

    def set_knee_angles(self, beta_rad: Mapping[Wheel, float]) -> None:
        self._knees.set_angles(beta_rad)

    def set_battery_v(self, voltage_v: float) -> None:
        for unit in self._all_units:
            unit.battery_v = voltage_v

    # ---- fault injection ----------------------------------------------------------------

    def inject_fault(self, port: str, address: int, fault: UnitFault) -> None:
        """Force misbehaviour on one unit (or, for the knee port, silence the board)."""
        if port == self._wiring.knee_sensors.port:
            self._knees.silent = fault.silent
            return
        try:
            self._units[port][address].fault = fault
        except KeyError:
            raise KeyError(f"no unit 0x{address:02X} on port {port!r}") from None

    def clear_faults(self) -> None:
        self._knees.silent = False
        for unit in self._all_units:
            unit.fault = UnitFault()

    def unit(self, port: str, address: int) -> EmulatedRoboClaw:
        """The emulated unit itself, for inspection in tests and logs."""
        return self._units[port][address]

    def close(self) -> None:
        for p in self._ptys.values():
            for fd in (p.master_fd, p.slave_fd):
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._ptys.clear()
        self._by_fd = {}

    def __enter__(self) -> RoboClawBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
