"""The rover's eight motors as the control loop sees them: duty per actuator, feedback per actuator.

Maps `Actuator` (wheel or leg motor of a corner) to its port, unit and channel through the
wiring file, applies each actuator's direction sign, and batches a tick's traffic per unit:
one duty write (command 34, both channels) and two reads (78 encoders, 108 speeds). With the
wiring's `link.wheel_positions_every_tick` off, the encoders of units that drive only wheels
are read with the health instead (nothing steers on a wheel's position; odometry takes the
speeds), and their positions in the feedback are those of the last health read. The ports
are separate USB devices, so each exchange is started on every port before any answer is
awaited, and the knee-sensor board's read rides in the encoders' round: a tick costs three round
trips (encoders and knees, speeds, duties), not seventeen. What changes slowly — battery voltage
(24), error status (90) and the motor currents (49), which no control loop uses — is read by
`read_health`, at a lower rate of the caller's choosing, ports overlapped too.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from typing import Any, Protocol

from companion.clock import Clock
from companion.drivers.knee_sensors import KneeReading, KneeSensorBoard
from companion.drivers.packet_serial import Cmd
from companion.drivers.roboclaw import (
    ERROR_MASK,
    RoboClaw,
    decode_currents,
    decode_encoders,
    decode_speeds,
    describe_status,
    duties_payload,
)
from companion.drivers.roboclaw_link import PacketSerialPort, PendingExchange, await_replies
from companion.params.vehicle import VehicleParams
from companion.params.wiring import (
    Actuator,
    ActuatorKind,
    ActuatorWiring,
    Channel,
    WiringParams,
    counts_per_rad,
    encoder_angle_rad,
)

__all__ = [
    "ActuatorDriver",
    "MotorFeedback",
    "RoboClawActuators",
    "UnitHealth",
]

log = logging.getLogger(__name__)

UnitKey = tuple[str, int]  # (port name, address)


@dataclass(frozen=True)
class MotorFeedback:
    """One actuator's state, in its own positive sense, at `t_s` on the loop's clock."""

    t_s: float
    position_counts: int
    speed_counts_per_s: int
    current_a: float
    angle_rad: float  # output shaft; hips absolute: the wiring's homing angle at count 0
    speed_radps: float  # output shaft


@dataclass(frozen=True)
class UnitHealth:
    port: str
    address: int
    t_s: float
    battery_v: float
    status_bits: int

    @property
    def flags(self) -> list[str]:
        return describe_status(self.status_bits)

    @property
    def has_error(self) -> bool:
        return bool(self.status_bits & ERROR_MASK)


class ActuatorDriver(Protocol):
    """What the control loop needs from its motor drives (RoboClaw or another backend)."""

    def set_duties(self, duties: Mapping[Actuator, float]) -> None: ...

    def stop(self) -> None: ...

    def read_feedback(self) -> dict[Actuator, MotorFeedback]: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class _Slot:
    key: UnitKey  # (port name, address)
    unit: RoboClaw
    channel: Channel
    direction: int
    counts_per_rad: float
    wiring: ActuatorWiring


def _write_starter(unit: RoboClaw, command: Cmd, payload: bytes) -> Callable[[], PendingExchange]:
    return lambda: unit.port.start_write(unit.address, command, payload)


def _read_starter(unit: RoboClaw, command: Cmd, data_bytes: int) -> Callable[[], PendingExchange]:
    return lambda: unit.port.start_read(unit.address, command, data_bytes)


class RoboClawActuators:
    """All RoboClaw-driven actuators of the wiring file."""

    def __init__(
        self,
        wiring: WiringParams,
        ports: Mapping[str, PacketSerialPort],
        vehicle: VehicleParams,
        clock: Clock,
        knees: KneeSensorBoard | None = None,
    ) -> None:
        self._clock = clock
        self._ports = dict(ports)
        self.knees = knees  # the knee-sensor board beside the leg RoboClaws (wiring contract 3)
        self._units: dict[UnitKey, RoboClaw] = {}
        self._slots: dict[Actuator, _Slot] = {}
        for actuator, w in sorted(wiring.actuators.items()):
            unit = self._units.get((w.port, w.address))
            if unit is None:
                unit = RoboClaw(self._ports[w.port], w.address)
                self._units[(w.port, w.address)] = unit
            cpr = counts_per_rad(vehicle, actuator.kind)
            self._slots[actuator] = _Slot((w.port, w.address), unit, w.channel, w.direction, cpr, w)
        self.versions: dict[UnitKey, str] = {}
        self._currents: dict[UnitKey, Any] = {}  # the last reply of each unit to command 49
        self._encoders: dict[UnitKey, Any] = {}  # the last reply of each unit to command 78
        # Units whose encoders are read every tick: all, or (wheel positions at the health
        # rate) those that drive a hip, whose angle the suspension needs every tick.
        self._tick_encoder_units = {
            slot.key
            for actuator, slot in self._slots.items()
            if wiring.link.wheel_positions_every_tick or actuator.kind is not ActuatorKind.WHEEL
        }
        # The knee reading taken in the last read_feedback's encoder round (or its error),
        # until read_knees hands it over.
        self._knees_taken: KneeReading | Exception | None = None

    @classmethod
    def open(
        cls, wiring: WiringParams, vehicle: VehicleParams, clock: Clock, serial_timeout_s: float
    ) -> RoboClawActuators:
        """Open every RoboClaw port and the knee-sensor board of the wiring, then `start`."""
        ports: dict[str, PacketSerialPort] = {}
        knees: KneeSensorBoard | None = None
        try:
            for name in wiring.units():
                p = wiring.ports[name]
                ports[name] = PacketSerialPort(p.device, p.baud, wiring.link, clock)
            k = wiring.knee_sensors
            kp = wiring.ports[k.port]
            knees = KneeSensorBoard.open(kp.device, kp.baud, k, wiring.link, clock)
            actuators = cls(wiring, ports, vehicle, clock, knees)
            actuators.start(serial_timeout_s)
        except Exception:
            for port in ports.values():
                port.close()
            if knees is not None:
                knees.close()
            raise
        return actuators

    def start(self, serial_timeout_s: float) -> None:
        """Identify every unit, set its serial timeout, zero its duties."""
        for key, unit in self._units.items():
            self.versions[key] = unit.start(serial_timeout_s)
        self.stop()

    def set_duties(self, duties: Mapping[Actuator, float]) -> None:
        """Duty in [-1, 1] per actuator; one packet per unit. Unlisted channels keep theirs."""
        per_unit: dict[UnitKey, dict[Channel, float]] = {}
        for actuator, duty in duties.items():
            slot = self._slots[actuator]
            per_unit.setdefault(slot.key, {})[slot.channel] = slot.direction * duty
        starts: dict[UnitKey, Callable[[], PendingExchange]] = {}
        for key, channels in per_unit.items():
            unit = self._units[key]
            if len(channels) == 2:
                payload = duties_payload(channels[Channel.M1], channels[Channel.M2])
                starts[key] = _write_starter(unit, Cmd.DUTY_M1M2, payload)
            else:
                ((channel, duty),) = channels.items()
                cmd = Cmd.DUTY_M1 if channel is Channel.M1 else Cmd.DUTY_M2
                starts[key] = _write_starter(unit, cmd, duties_payload(duty, 0.0)[:2])
        self._overlapped(starts)

    def stop(self) -> None:
        zero = duties_payload(0.0, 0.0)
        self._overlapped(
            {k: _write_starter(u, Cmd.DUTY_M1M2, zero) for k, u in self._units.items()}
        )

    def read_feedback(self) -> dict[Actuator, MotorFeedback]:
        """Encoders (78) and speeds (108) of every unit, and the knee board in the encoders'
        round, ports overlapped; the currents (49), and with wheel positions at the health
        rate the wheel units' encoders, of the last `read_health` (read here once when there
        is none yet)."""
        t_s = self._clock.now_s()
        self._knees_taken = None
        board = self.knees
        knees = (board.port, board.start_read()) if board is not None else None
        try:
            due = self._tick_encoder_units | (self._units.keys() - self._encoders.keys())
            starts = self._read_starts(Cmd.READ_ENCODERS, 8, due)
            self._encoders.update(self._overlapped(starts, knees, self._take_knees))
            encoders = self._encoders
        finally:
            if knees is not None and self._knees_taken is None:
                # The round failed before it read the knees: their answer on its own.
                self._take_knees(knees[1])
        speeds = self._read_all(Cmd.READ_AVERAGE_SPEEDS, 8)
        if not self._currents:
            self._currents = self._read_all(Cmd.READ_CURRENTS, 4)
        currents = self._currents
        # Each unit's three replies decoded once, for both of its channels.
        decoded = {
            key: (
                decode_encoders(encoders[key]),
                decode_speeds(speeds[key]),
                decode_currents(currents[key]),
            )
            for key in self._units
        }
        out: dict[Actuator, MotorFeedback] = {}
        for actuator, slot in self._slots.items():
            i = 0 if slot.channel is Channel.M1 else 1
            unit_encoders, unit_speeds, unit_currents = decoded[slot.key]
            position = slot.direction * unit_encoders[i]
            speed = slot.direction * unit_speeds[i]
            out[actuator] = MotorFeedback(
                t_s=t_s,
                position_counts=position,
                speed_counts_per_s=speed,
                current_a=slot.direction * unit_currents[i],
                angle_rad=encoder_angle_rad(slot.wiring, position, slot.counts_per_rad),
                speed_radps=speed / slot.counts_per_rad,
            )
        return out

    def _take_knees(self, pending: PendingExchange, outcome: Any = None) -> None:
        """Keep for `read_knees` the board's reading from its first attempt's `outcome` (or,
        None, a wait of its own), or the error it ended with."""
        board = self.knees
        if board is None:
            return
        try:
            if outcome is None:
                self._knees_taken = board.finish_read(pending)
            else:
                self._knees_taken = board.conclude_read(pending, outcome)
        except Exception as exc:  # kept for read_knees, which reports it; feedback goes on
            self._knees_taken = exc

    def _read_starts(
        self, command: Cmd, data_bytes: int, keys: AbstractSet[UnitKey] | None = None
    ) -> dict[UnitKey, Callable[[], PendingExchange]]:
        return {
            k: _read_starter(u, command, data_bytes)
            for k, u in self._units.items()
            if keys is None or k in keys
        }

    def _read_all(
        self, command: Cmd, data_bytes: int, keys: AbstractSet[UnitKey] | None = None
    ) -> dict[UnitKey, Any]:
        """One read of every unit (of `keys` when given), ports overlapped."""
        return self._overlapped(self._read_starts(command, data_bytes, keys))

    def _overlapped(
        self,
        starts: Mapping[UnitKey, Callable[[], PendingExchange]],
        extra: tuple[PacketSerialPort, PendingExchange] | None = None,
        take_extra: Callable[[PendingExchange, Any], None] | None = None,
    ) -> dict[UnitKey, Any]:
        """Run one exchange per unit, at most one outstanding per port at a time.

        Each round sends on every port that has work before reading any answer, and waits
        on all of them at once (`await_replies`), so the round trips of separate USB devices
        overlap instead of adding up. `extra`, an exchange already started on a port of its
        own (the knee board), is waited on in the first round; `take_extra` gets its first
        attempt's outcome before any unit's failure is raised.
        """
        remaining = dict(starts)
        results: dict[UnitKey, Any] = {}
        while remaining or extra is not None:
            this_round: dict[UnitKey, PendingExchange] = {}
            for key in list(remaining):
                if all(key[0] != other[0] for other in this_round):
                    this_round[key] = remaining.pop(key)()
            exchanges = [(self._units[k].port, p) for k, p in this_round.items()]
            if extra is not None:
                exchanges.append(extra)
            outcomes = await_replies(exchanges)
            if extra is not None:
                if take_extra is not None:
                    take_extra(extra[1], outcomes[-1])
                extra = None
                outcomes.pop()
            for (key, pending), outcome in zip(this_round.items(), outcomes, strict=True):
                results[key] = self._units[key].port.conclude(pending, outcome)
        return results

    def reset_encoders(self) -> None:
        for unit in self._units.values():
            unit.reset_encoders()

    def read_health(self) -> list[UnitHealth]:
        """Main battery voltage (24), status (90) and motor currents (49, for the feedback) of
        every unit, and the encoders (78) of those not read every tick, ports overlapped."""
        batteries = self._read_all(Cmd.READ_MAIN_BATTERY, 2)
        statuses = self._read_all(Cmd.READ_STATUS, 4)
        self._currents = self._read_all(Cmd.READ_CURRENTS, 4)
        slow = self._units.keys() - self._tick_encoder_units
        if slow:
            self._encoders.update(self._read_all(Cmd.READ_ENCODERS, 8, slow))
        out = []
        for (port, address), unit in self._units.items():
            battery_v = struct.unpack(">H", batteries[(port, address)])[0] / 10.0
            bits = int(struct.unpack(">I", statuses[(port, address)])[0])
            health = UnitHealth(port, address, self._clock.now_s(), battery_v, bits)
            if bits:
                log.warning("%r: %s", unit, ", ".join(health.flags))
            out.append(health)
        return out

    def read_knees(self) -> KneeReading | None:
        """The four knee angles β from the sensor board (None when there is no board): the
        reading the last `read_feedback` took, once, else a read of its own."""
        taken, self._knees_taken = self._knees_taken, None
        if isinstance(taken, Exception):
            raise taken
        if taken is not None:
            return taken
        return self.knees.read() if self.knees is not None else None

    def close(self) -> None:
        for port in self._ports.values():
            port.close()
        if self.knees is not None:
            self.knees.close()
