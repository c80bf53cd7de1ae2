"""The wiring's data, loaded from `params/wiring.yaml` by `companion.params.wiring` (which
re-exports all of it): ports, actuators on their RoboClaw channels, the knee-sensor board, and
the encoder conversions the companion and the SITL bridge share, α = α₀ + counts / (counts per
rad) (the hip homing reference is described in `companion.params.wiring`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum

from companion.geometry import Wheel
from companion.params.schema import ParamError, flag, integer, number
from companion.params.vehicle import VehicleParams

__all__ = [
    "ALL_ACTUATORS",
    "BAUD_RATES",
    "Actuator",
    "ActuatorKind",
    "ActuatorWiring",
    "Channel",
    "KneeInput",
    "KneeSensorWiring",
    "LinkParams",
    "PortWiring",
    "SpeedControlParams",
    "WiringParams",
    "counts_per_rad",
    "encoder_angle_rad",
    "encoder_counts",
]

# Baud rates a RoboClaw accepts in packet serial (manual, "Packet Serial Baud Rate"). Over USB
# the rate is ignored by the controller but must still be one of these for the TTL pins.
BAUD_RATES = (2400, 9600, 19200, 38400, 57600, 115200, 230400, 460800)


class ActuatorKind(StrEnum):
    WHEEL = "wheel"
    LEG = "leg"


class Channel(StrEnum):
    M1 = "M1"
    M2 = "M2"


@dataclass(frozen=True, order=True)
class Actuator:
    """One motor of the rover: the wheel motor or the leg (hip) motor of a corner.

    The control loop keys its per-motor dicts by these a few dozen times a tick: the hash is
    computed once, and `wheel_motor`/`leg_motor` hand out one shared instance per motor (a
    dict lookup then finds its key by identity, without comparing fields)."""

    kind: ActuatorKind
    wheel: Wheel
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hash", hash((self.kind, self.wheel)))

    def __hash__(self) -> int:
        return self._hash

    def __reduce__(self) -> tuple[type[Actuator], tuple[ActuatorKind, Wheel]]:
        # Rebuilt from its fields, so a copy in another process hashes as that process does.
        return (type(self), (self.kind, self.wheel))

    @classmethod
    def wheel_motor(cls, wheel: Wheel) -> Actuator:
        return _WHEEL_MOTORS[wheel]

    @classmethod
    def leg_motor(cls, wheel: Wheel) -> Actuator:
        return _LEG_MOTORS[wheel]

    @property
    def key(self) -> str:
        """Name in the wiring file: `wheel_2`, `leg_4`."""
        return _KEYS[self]

    @classmethod
    def from_key(cls, key: str) -> Actuator:
        kind, _, number_text = key.partition("_")
        try:
            return _MOTORS[ActuatorKind(kind)][Wheel(int(number_text))]
        except ValueError as exc:
            raise ParamError(f"{key!r} is not wheel_1..wheel_4 or leg_1..leg_4") from exc


# The one shared instance of each motor (class doc), by kind and corner.
_MOTORS = {k: {w: Actuator(k, w) for w in Wheel} for k in ActuatorKind}
_WHEEL_MOTORS, _LEG_MOTORS = _MOTORS[ActuatorKind.WHEEL], _MOTORS[ActuatorKind.LEG]
ALL_ACTUATORS = tuple(a for motors in _MOTORS.values() for a in motors.values())
_KEYS = {a: f"{a.kind.value}_{int(a.wheel)}" for a in ALL_ACTUATORS}


@dataclass(frozen=True)
class PortWiring:
    device: str
    baud: int


@dataclass(frozen=True)
class ActuatorWiring:
    port: str
    address: int
    channel: Channel
    direction: int  # +1 or -1
    # Output-shaft angle at which the encoder reads 0 (legs: the homing stop; wheels: 0).
    angle_at_zero_rad: float = 0.0


@dataclass(frozen=True)
class KneeInput:
    """One knee potentiometer: board input 0-3 and its linear calibration."""

    input: int
    counts_at_zero: float
    counts_per_rad: float

    def angle_rad(self, counts: int) -> float:
        return (counts - self.counts_at_zero) / self.counts_per_rad

    def counts(self, angle_rad: float) -> float:
        return self.counts_at_zero + angle_rad * self.counts_per_rad


@dataclass(frozen=True)
class KneeSensorWiring:
    port: str
    address: int
    adc_max_counts: int
    knees: Mapping[Wheel, KneeInput]


@dataclass(frozen=True)
class LinkParams:
    reply_timeout_s: float = number(
        0.02, "s", 0.002, 1.0, "longest wait for a whole reply before an attempt fails"
    )
    retries: int = integer(2, "", 0, 10, "extra attempts after a failed exchange")
    # A dataclass default as well as the schema's, so that code building a LinkParams by hand
    # from the two fields above keeps the every-tick traffic it was written against.
    wheel_positions_every_tick: bool = dataclasses.field(
        default=True,
        metadata=flag(
            True,
            "read the wheel units' encoders (78) every tick; off: at the health rate (odometry"
            " uses the speeds, 108, which are read every tick either way)",
        ).metadata,
    )


@dataclass(frozen=True)
class SpeedControlParams:
    """The controllers' velocity PID (Motion Studio settings), used by commands 35-40."""

    wheel_qpps: int = integer(
        6100, "counts/s", 1, 10_000_000, "wheel encoder speed at full duty (QPPS)"
    )
    leg_qpps: int = integer(6100, "counts/s", 1, 10_000_000, "leg encoder speed at full duty")
    kp: float = number(1.0, "duty", 0.0, 100.0, "proportional gain per QPPS of speed error")
    ki: float = number(2.0, "duty/s", 0.0, 1000.0, "integral gain per QPPS of error per second")


@dataclass(frozen=True)
class WiringParams:
    ports: Mapping[str, PortWiring]
    actuators: Mapping[Actuator, ActuatorWiring]
    knee_sensors: KneeSensorWiring
    link: LinkParams
    speed_control: SpeedControlParams

    def units(self) -> dict[str, list[int]]:
        """Port name -> RoboClaw addresses on it (sorted), as the actuators use them."""
        out: dict[str, set[int]] = {}
        for wiring in self.actuators.values():
            out.setdefault(wiring.port, set()).add(wiring.address)
        return {port: sorted(addresses) for port, addresses in out.items()}

    def with_devices(self, devices: Mapping[str, str]) -> WiringParams:
        """A copy with the device paths of the named ports replaced."""
        unknown = sorted(set(devices) - set(self.ports))
        if unknown:
            raise ParamError(f"ports file names unknown port {unknown[0]!r}")
        ports = {
            name: replace(p, device=devices.get(name, p.device)) for name, p in self.ports.items()
        }
        return replace(self, ports=ports)


def counts_per_rad(vehicle: VehicleParams, kind: ActuatorKind) -> float:
    """Encoder counts per radian of the actuator's output shaft (wheel or hip)."""
    motor = vehicle.leg_motor if kind is ActuatorKind.LEG else vehicle.wheel_motor
    return vehicle.encoder.counts_per_output_rev(motor.gear_ratio) / (2.0 * math.pi)


def encoder_angle_rad(wiring: ActuatorWiring, counts: int, counts_per_rad: float) -> float:
    """Output-shaft angle of an encoder reading (in the actuator's own sense): α₀ + n / k."""
    return wiring.angle_at_zero_rad + counts / counts_per_rad


def encoder_counts(wiring: ActuatorWiring, angle_rad: float, counts_per_rad: float) -> int:
    """The encoder reading at an output-shaft angle: the inverse of `encoder_angle_rad`."""
    return round((angle_rad - wiring.angle_at_zero_rad) * counts_per_rad)
