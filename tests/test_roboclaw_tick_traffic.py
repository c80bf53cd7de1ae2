"""A control tick's serial traffic (companion driver against the emulator over real ptys):
three round trips per RoboClaw port (two on a wheel port with wheel positions at the health
rate), the knee board in the encoders' round, slow reads in `read_health`."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import pytest

from companion.clock import MonotonicClock
from companion.drivers.roboclaw_actuators import RoboClawActuators
from companion.drivers.roboclaw_link import RoboClawTimeout
from companion.geometry import Wheel
from companion.params import load_vehicle
from companion.params.wiring import Actuator, LinkParams, WiringParams, load_wiring
from sitl_bridge.roboclaw import RoboClawBus, UnitFault
from sitl_bridge.roboclaw.serve import ServeThread

# Generous reply timeout: the emulator thread shares the CPU with the whole test run.
LINK = LinkParams(reply_timeout_s=0.2, retries=1)
BETA_RAD = {w: math.radians(60.0 + 5.0 * int(w)) for w in Wheel}


Rig = tuple[RoboClawBus, ServeThread, RoboClawActuators, WiringParams]


@pytest.fixture
def rig() -> Iterator[Rig]:
    yield from _rig(LINK)


@pytest.fixture
def slow_wheel_rig() -> Iterator[Rig]:
    """Wheel positions at the health rate (`link.wheel_positions_every_tick` off)."""
    yield from _rig(replace(LINK, wheel_positions_every_tick=False))


def _rig(link: LinkParams) -> Iterator[Rig]:
    clock = MonotonicClock()
    wiring = replace(load_wiring(), link=link)
    vehicle = load_vehicle()
    with RoboClawBus(wiring, vehicle, clock) as bus, ServeThread(bus, clock.now_s) as th:
        with th.lock:
            bus.set_knee_angles(BETA_RAD)
        actuators = RoboClawActuators.open(
            wiring.with_devices(bus.ports()), vehicle, clock, serial_timeout_s=0.5
        )
        try:
            yield bus, th, actuators, wiring
        finally:
            actuators.close()


def _exchanges(actuators: RoboClawActuators) -> dict[str, int]:
    counts = {name: port.attempts for name, port in actuators._ports.items()}
    assert actuators.knees is not None
    counts["knee_sensors"] = actuators.knees.port.attempts
    return counts


def _tick(actuators: RoboClawActuators, duty: float) -> None:
    actuators.read_feedback()
    actuators.read_knees()
    actuators.set_duties({a: duty for a in actuators._slots})


def _per_tick(actuators, ticks: int = 10) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Exchanges per port and tick over `ticks` ticks."""
    before = _exchanges(actuators)
    for k in range(ticks):
        _tick(actuators, 0.01 * k)
    after = _exchanges(actuators)
    return {name: (after[name] - before[name]) / ticks for name in after}


def test_a_tick_is_three_exchanges_per_port_and_one_for_the_knees(rig) -> None:  # type: ignore[no-untyped-def]
    _, _, actuators, _ = rig
    _tick(actuators, 0.0)  # the first feedback also reads the currents once
    per_tick = _per_tick(actuators)
    # Encoders (78), speeds (108), duties (34) on each RoboClaw port; one read on the knee board.
    assert per_tick == {
        "wheels_front": 3.0,
        "wheels_rear": 3.0,
        "legs_front": 3.0,
        "legs_rear": 3.0,
        "knee_sensors": 1.0,
    }


def test_knees_come_with_the_feedback_and_currents_with_the_health_read(rig) -> None:  # type: ignore[no-untyped-def]
    bus, th, actuators, wiring = rig
    wheel = Actuator.wheel_motor(Wheel.FRONT_LEFT)
    with th.lock:
        bus.set_feedback(wheel, 1234, 567, 2.5)
    feedback = actuators.read_feedback()
    exchanges = _exchanges(actuators)["knee_sensors"]
    knees = actuators.read_knees()  # the reading the feedback's round took: no exchange
    assert _exchanges(actuators)["knee_sensors"] == exchanges
    assert feedback[wheel].position_counts == 1234 * wiring.actuators[wheel].direction
    assert knees is not None and knees.t_s >= feedback[wheel].t_s
    again = actuators.read_knees()  # handed over once: a second call reads the board
    assert _exchanges(actuators)["knee_sensors"] == exchanges + 1
    assert again is not None and again.t_s > knees.t_s
    for w in Wheel:
        assert knees.beta_rad[w] == pytest.approx(BETA_RAD[w], abs=math.radians(0.5))
    first_current = feedback[wheel].current_a
    assert abs(first_current) == pytest.approx(2.5, abs=0.01)
    with th.lock:
        bus.set_feedback(wheel, 1300, 567, 4.0)
    feedback = actuators.read_feedback()
    assert feedback[wheel].position_counts == 1300 * wiring.actuators[wheel].direction
    assert feedback[wheel].current_a == first_current  # currents are slow: not read each tick
    health = actuators.read_health()
    assert len(health) == 4 and all(h.battery_v > 0.0 for h in health)
    assert abs(actuators.read_feedback()[wheel].current_a) == pytest.approx(4.0, abs=0.01)


def test_a_silent_knee_board_fails_the_knee_read_not_the_motor_feedback(rig) -> None:  # type: ignore[no-untyped-def]
    bus, th, actuators, _ = rig
    with th.lock:
        bus.inject_fault("knee_sensors", 0x90, UnitFault(silent=True))
    feedback = actuators.read_feedback()
    assert len(feedback) == 8
    with pytest.raises(RoboClawTimeout, match="no reply"):
        actuators.read_knees()
    with th.lock:
        bus.clear_faults()
    actuators.read_feedback()
    knees = actuators.read_knees()
    assert knees is not None and set(knees.beta_rad) == set(Wheel)


def test_wheel_positions_at_the_health_rate_save_a_round_trip_per_wheel_port(
    slow_wheel_rig: Rig,
) -> None:
    bus, th, actuators, wiring = slow_wheel_rig
    wheel = Actuator.wheel_motor(Wheel.FRONT_LEFT)
    leg = Actuator.leg_motor(Wheel.FRONT_LEFT)
    sign = wiring.actuators[wheel].direction
    with th.lock:
        bus.set_feedback(wheel, 1234, 567, 2.5)
        bus.set_feedback(leg, 40, -8, 1.0)
    first = actuators.read_feedback()  # no wheel encoder reply yet: read them all once
    assert first[wheel].position_counts == 1234 * sign
    actuators.read_knees()
    actuators.set_duties({a: 0.0 for a in actuators._slots})
    per_tick = _per_tick(actuators)
    # Speeds (108) and duties (34) on the wheel ports; the leg ports keep their encoders (78).
    assert per_tick == {
        "wheels_front": 2.0,
        "wheels_rear": 2.0,
        "legs_front": 3.0,
        "legs_rear": 3.0,
        "knee_sensors": 1.0,
    }
    with th.lock:
        bus.set_feedback(wheel, 1300, 600, 2.5)
        bus.set_feedback(leg, 55, -8, 1.0)
    feedback = actuators.read_feedback()
    # Speeds and hip positions are this tick's; the wheel position is the last health read's.
    assert feedback[leg].position_counts == 55 * wiring.actuators[leg].direction
    assert feedback[wheel].speed_counts_per_s == 600 * sign
    assert feedback[wheel].position_counts == 1234 * sign
    health_before = _exchanges(actuators)
    actuators.read_health()
    health_after = _exchanges(actuators)
    # Battery (24), status (90), currents (49), and the wheel units' encoders (78).
    assert health_after["wheels_front"] - health_before["wheels_front"] == 4
    assert health_after["legs_front"] - health_before["legs_front"] == 3
    assert actuators.read_feedback()[wheel].position_counts == 1300 * sign
