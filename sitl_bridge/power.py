"""Electrical power and energy per motor and in total, for battery sizing (thesis §10: the
prototype's power draw was measured in the field for the same purpose).

Each motor's electrical power is what `sitl_bridge.motor.motor_output` reports: the armature
voltage times its current, i.e. the power the RoboClaw draws from the pack for it (the
H-bridge losses are not modelled), negative when the motor brakes regeneratively. The pack
current is the sum of those powers over the pack voltage, plus the electronics' idle load.
Energies integrate power over each step: `drawn` counts only what leaves the pack, `net`
subtracts what regeneration returned.

Motors are named by key (`wheel_2`, `leg_4`: the keys of `params/wiring.yaml`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["EnergyMeter", "MotorEnergy", "PowerLedger", "pack_current_a", "record"]

_JOULES_PER_WH = 3600.0


@dataclass(frozen=True)
class MotorEnergy:
    power_w: float = 0.0  # over the last step
    peak_power_w: float = 0.0
    drawn_j: float = 0.0  # energy taken from the pack
    net_j: float = 0.0  # drawn minus regenerated

    @property
    def drawn_wh(self) -> float:
        return self.drawn_j / _JOULES_PER_WH


@dataclass(frozen=True)
class PowerLedger:
    t_s: float = 0.0  # time covered
    motors: Mapping[str, MotorEnergy] = field(default_factory=dict)
    idle: MotorEnergy = field(default_factory=MotorEnergy)

    @property
    def total_power_w(self) -> float:
        return sum(m.power_w for m in self.motors.values()) + self.idle.power_w

    @property
    def total_drawn_j(self) -> float:
        return sum(m.drawn_j for m in self.motors.values()) + self.idle.drawn_j

    @property
    def total_net_j(self) -> float:
        return sum(m.net_j for m in self.motors.values()) + self.idle.net_j

    @property
    def total_drawn_wh(self) -> float:
        return self.total_drawn_j / _JOULES_PER_WH

    @property
    def mean_power_w(self) -> float:
        return self.total_net_j / self.t_s if self.t_s > 0.0 else 0.0


def _add(entry: MotorEnergy, power_w: float, dt_s: float) -> MotorEnergy:
    energy = power_w * dt_s
    return MotorEnergy(
        power_w=power_w,
        peak_power_w=max(entry.peak_power_w, power_w),
        drawn_j=entry.drawn_j + max(0.0, energy),
        net_j=entry.net_j + energy,
    )


def record(
    ledger: PowerLedger, motor_power_w: Mapping[str, float], idle_w: float, dt_s: float
) -> PowerLedger:
    """The ledger after `dt_s` seconds at these electrical powers."""
    if dt_s < 0.0:
        raise ValueError(f"power step must not be negative, got {dt_s} s")
    motors = dict(ledger.motors)
    for name, power in motor_power_w.items():
        motors[name] = _add(motors.get(name, MotorEnergy()), power, dt_s)
    return PowerLedger(ledger.t_s + dt_s, motors, _add(ledger.idle, idle_w, dt_s))


class EnergyMeter:
    """`record` step after step, kept as running sums: the same arithmetic in the same order
    (so the same floats), without a new ledger per physics step; `ledger()` is the
    `PowerLedger` those steps make."""

    def __init__(self) -> None:
        self._t_s = 0.0
        # name -> [power_w, peak_power_w, drawn_j, net_j], in the order first seen.
        self._sums: dict[str, list[float]] = {}
        self._idle = [0.0, 0.0, 0.0, 0.0]

    def add(self, motor_power_w: Mapping[str, float], idle_w: float, dt_s: float) -> None:
        if dt_s < 0.0:
            raise ValueError(f"power step must not be negative, got {dt_s} s")
        sums = self._sums
        for name, power in motor_power_w.items():
            entry = sums.get(name)
            if entry is None:
                entry = sums[name] = [0.0, 0.0, 0.0, 0.0]
            _accumulate(entry, power, dt_s)
        _accumulate(self._idle, idle_w, dt_s)
        self._t_s += dt_s

    def ledger(self) -> PowerLedger:
        motors = {name: MotorEnergy(*entry) for name, entry in self._sums.items()}
        return PowerLedger(self._t_s, motors, MotorEnergy(*self._idle))


def _accumulate(entry: list[float], power_w: float, dt_s: float) -> None:
    """`_add` in place."""
    energy = power_w * dt_s
    entry[0] = power_w
    entry[1] = max(entry[1], power_w)
    entry[2] = entry[2] + max(0.0, energy)
    entry[3] = entry[3] + energy


def pack_current_a(motor_power_w: Mapping[str, float], idle_w: float, pack_v: float) -> float:
    """Current drawn from the pack (discharging positive) by the motors and electronics."""
    if pack_v <= 0.0:
        raise ValueError(f"pack voltage must be positive, got {pack_v} V")
    return (sum(motor_power_w.values()) + idle_w) / pack_v
