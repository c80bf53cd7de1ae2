"""Battery sag with current and the power ledger: closed-form checks."""

from __future__ import annotations

import random

import pytest

from companion.params import load_vehicle
from companion.params.vehicle import BatteryParams
from sitl_bridge.battery import Battery, battery_step, initial_state, open_circuit_v
from sitl_bridge.motor import motor_output
from sitl_bridge.power import EnergyMeter, PowerLedger, pack_current_a, record


def pack() -> BatteryParams:
    return load_vehicle().battery


def test_voltage_sags_by_the_internal_resistance() -> None:
    b = pack()
    s = battery_step(initial_state(b, 1.0), 50.0, b, 0.0)
    assert s.voltage_v == pytest.approx(b.voltage_full_v - b.internal_resistance_ohm * 50.0)
    assert open_circuit_v(b, 0.5) == pytest.approx(0.5 * (b.voltage_full_v + b.voltage_empty_v))


def test_charge_is_counted_and_soc_falls_linearly() -> None:
    b = pack()
    battery = Battery(b, soc=1.0)
    for _ in range(3600):  # one hour at a quarter of the capacity
        battery.draw(0.25 * b.capacity_ah, 1.0)
    assert battery.state.soc == pytest.approx(0.75)
    assert battery.state.charge_used_ah == pytest.approx(0.25 * b.capacity_ah)
    assert battery.voltage_v == pytest.approx(
        open_circuit_v(b, 0.75) - b.internal_resistance_ohm * 0.25 * b.capacity_ah
    )


def test_regeneration_never_charges_above_full() -> None:
    b = pack()
    s = battery_step(initial_state(b, 1.0), -10.0, b, 100.0)
    assert s.soc == 1.0
    assert s.voltage_v == pytest.approx(b.voltage_full_v + 10.0 * b.internal_resistance_ohm)
    with pytest.raises(ValueError, match="state of charge"):
        initial_state(b, 1.5)


def test_ledger_integrates_energy_per_motor_and_in_total() -> None:
    ledger = PowerLedger()
    for _ in range(100):
        ledger = record(ledger, {"wheel_1": 40.0, "leg_1": -10.0}, idle_w=15.0, dt_s=0.1)
    assert ledger.t_s == pytest.approx(10.0)
    assert ledger.motors["wheel_1"].drawn_j == pytest.approx(400.0)
    assert ledger.motors["leg_1"].drawn_j == 0.0  # regenerating draws nothing
    assert ledger.motors["leg_1"].net_j == pytest.approx(-100.0)
    assert ledger.total_drawn_j == pytest.approx(400.0 + 150.0)
    assert ledger.total_net_j == pytest.approx(400.0 - 100.0 + 150.0)
    assert ledger.mean_power_w == pytest.approx(45.0)
    assert ledger.total_drawn_wh == pytest.approx(550.0 / 3600.0)
    assert ledger.motors["wheel_1"].peak_power_w == 40.0


def test_pack_current_carries_the_motor_power() -> None:
    v = load_vehicle()
    out = motor_output(v.wheel_motor, 12.0, 2.0)  # a wheel at half duty of a 24 V pack
    current = pack_current_a({"wheel_1": out.electrical_power_w}, idle_w=0.0, pack_v=24.0)
    # PWM: the pack supplies the duty share of the armature current.
    assert current == pytest.approx(0.5 * out.current_a)
    with pytest.raises(ValueError, match="pack voltage"):
        pack_current_a({}, 0.0, 0.0)


def test_energy_meter_gives_exactly_the_ledger_of_record_step_by_step() -> None:
    rng = random.Random(11)
    names = ["wheel_1", "leg_1", "wheel_2", "leg_2"]
    ledger, meter = PowerLedger(), EnergyMeter()
    for _ in range(500):
        # Driving and regenerating, and a motor that appears only later.
        powers = {n: rng.uniform(-60.0, 120.0) for n in names[: rng.randint(2, 4)]}
        dt_s = rng.choice([1.0 / 150.0, 0.02, 0.0])
        ledger = record(ledger, powers, 12.5, dt_s)
        meter.add(powers, 12.5, dt_s)
    assert meter.ledger() == ledger  # the same floats, not merely close
    with pytest.raises(ValueError, match="must not be negative"):
        meter.add({}, 0.0, -0.1)
