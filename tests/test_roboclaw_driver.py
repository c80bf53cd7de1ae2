"""The companion's RoboClaw driver (pyserial) against the emulator over real ptys.

The emulator runs in a serving thread on wall-clock time, as the bridge runs it; the driver
opens the pty path exactly as it would open /dev/ttyACM0.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from companion.clock import MonotonicClock
from companion.drivers.roboclaw import RoboClaw, describe_status
from companion.drivers.roboclaw_actuators import RoboClawActuators
from companion.drivers.roboclaw_link import (
    PacketSerialPort,
    RoboClawCrcError,
    RoboClawNack,
    RoboClawPortError,
    RoboClawTimeout,
)
from companion.geometry import Wheel
from companion.params import load_runtime, load_vehicle
from companion.params.wiring import (
    Actuator,
    ActuatorKind,
    Channel,
    LinkParams,
    WiringParams,
    load_wiring,
)
from sitl_bridge.roboclaw import FIRMWARE_VERSION, RoboClawBus, UnitFault
from sitl_bridge.roboclaw.serve import ServeThread

ROOT = Path(__file__).resolve().parents[1]
# Generous reply timeout: the emulator thread shares the CPU with the whole test run.
LINK = LinkParams(reply_timeout_s=0.2, retries=2)


@pytest.fixture
def clock() -> MonotonicClock:
    return MonotonicClock()


@pytest.fixture
def wiring() -> WiringParams:
    return replace(load_wiring(), link=LINK)


@pytest.fixture
def served(
    wiring: WiringParams, clock: MonotonicClock
) -> Iterator[tuple[RoboClawBus, ServeThread]]:
    with RoboClawBus(wiring, load_vehicle(), clock) as bus, ServeThread(bus, clock.now_s) as th:
        yield bus, th


@pytest.fixture
def front(served: tuple[RoboClawBus, ServeThread], clock: MonotonicClock) -> Iterator[RoboClaw]:
    bus, _ = served
    port = PacketSerialPort(bus.ports()["wheels_front"], 115200, LINK, clock)
    yield RoboClaw(port, 0x80)
    port.close()


def test_reads_version_encoders_battery_currents(
    served: tuple[RoboClawBus, ServeThread], front: RoboClaw
) -> None:
    bus, th = served
    assert front.read_version() == FIRMWARE_VERSION
    with th.lock:
        bus.set_feedback(Actuator.wheel_motor(Wheel.FRONT_LEFT), -4242, -800, 2.5)
        bus.set_battery_v(24.7)
    assert front.read_encoders() == (-4242, 0)
    enc = front.read_encoder(Channel.M1)
    assert enc.counts == -4242 and enc.backward
    assert front.read_speed_cps(Channel.M1) == -800
    assert front.read_average_speeds_cps() == (-800, 0)
    assert front.read_currents_a() == (2.5, 0.0)
    assert front.read_main_battery_v() == pytest.approx(24.7)
    assert front.read_status() == 0
    assert front.port.last_ok_s is not None


def test_drives_duty_and_speed(served: tuple[RoboClawBus, ServeThread], front: RoboClaw) -> None:
    bus, th = served
    front.set_duties(0.4, -0.2)
    with th.lock:
        assert bus.duty(Actuator.wheel_motor(Wheel.FRONT_LEFT)) == pytest.approx(0.4, abs=1e-4)
        assert bus.duty(Actuator.wheel_motor(Wheel.FRONT_RIGHT)) == pytest.approx(0.2, abs=1e-4)
    front.set_duty(Channel.M2, 0.0)
    with th.lock:
        assert bus.duty(Actuator.wheel_motor(Wheel.FRONT_RIGHT)) == 0.0
    front.set_speeds_accel_cps(100000, 1000, 0)
    front.set_speed_cps(Channel.M1, 500)
    front.set_speeds_cps(500, 500)
    front.reset_encoders()


def test_start_sets_the_serial_timeout_from_runtime_params(front: RoboClaw) -> None:
    timeout_s = load_runtime().failsafe.roboclaw_serial_timeout_s
    assert front.start(timeout_s) == FIRMWARE_VERSION
    assert front.read_serial_timeout_s() == pytest.approx(0.5)


def test_nack_is_typed_and_retries_are_bounded(
    served: tuple[RoboClawBus, ServeThread], front: RoboClaw
) -> None:
    bus, th = served
    unit = bus.unit("wheels_front", 0x80)
    with th.lock:
        bus.inject_fault("wheels_front", 0x80, UnitFault(wrong_ack=True))
        before = unit.received
    with pytest.raises(RoboClawNack, match=r"unit 0x80 command 32: acknowledged with 0x00"):
        front.set_duty(Channel.M1, 0.1)
    assert unit.received - before == 1 + LINK.retries


def test_missing_ack_times_out_after_bounded_retries(
    served: tuple[RoboClawBus, ServeThread], front: RoboClaw
) -> None:
    bus, th = served
    unit = bus.unit("wheels_front", 0x80)
    with th.lock:
        bus.inject_fault("wheels_front", 0x80, UnitFault(drop_acks=True))
        before = unit.received
    with pytest.raises(RoboClawTimeout, match="no reply"):
        front.set_duties(0.1, 0.1)
    assert unit.received - before == 1 + LINK.retries
    assert front.port.failures == 1 + LINK.retries


def test_bad_reply_crc_is_typed(served: tuple[RoboClawBus, ServeThread], front: RoboClaw) -> None:
    bus, th = served
    with th.lock:
        bus.inject_fault("wheels_front", 0x80, UnitFault(corrupt_replies=True))
    with pytest.raises(RoboClawCrcError, match="command 78: reply CRC"):
        front.read_encoders()


def test_one_lost_reply_is_recovered_by_a_retry(
    served: tuple[RoboClawBus, ServeThread], front: RoboClaw
) -> None:
    bus, th = served
    with th.lock:
        bus.inject_fault("wheels_front", 0x80, UnitFault(silent=True, frames=1))
    assert front.read_main_battery_v() > 20.0
    assert front.port.failures == 1


def test_silent_unit_times_out(served: tuple[RoboClawBus, ServeThread], front: RoboClaw) -> None:
    bus, th = served
    with th.lock:
        bus.inject_fault("wheels_front", 0x80, UnitFault(silent=True))
    with pytest.raises(RoboClawTimeout):
        front.read_version()


def test_missing_device_is_a_port_error(clock: MonotonicClock, tmp_path: Path) -> None:
    with pytest.raises(RoboClawPortError, match="cannot open serial port"):
        PacketSerialPort(str(tmp_path / "ttyACM9"), 115200, LINK, clock)


def test_an_exchange_on_a_closed_port_is_a_port_error(
    served: tuple[RoboClawBus, ServeThread], clock: MonotonicClock
) -> None:
    bus, _ = served
    port = PacketSerialPort(bus.ports()["wheels_front"], 115200, LINK, clock)
    unit = RoboClaw(port, 0x80)
    assert unit.read_status() >= 0
    port.close()
    with pytest.raises(RoboClawPortError):
        unit.read_status()
    with pytest.raises(RoboClawPortError):
        unit.set_duties(0.0, 0.0)


def test_status_flags_are_named() -> None:
    assert describe_status(0x010040) == ["M1 driver fault", "M1 over-current warning"]
    assert describe_status(0x80000000) == ["unknown flags 0x80000000"]


def test_actuators_apply_wiring_and_direction(
    served: tuple[RoboClawBus, ServeThread], wiring: WiringParams, clock: MonotonicClock
) -> None:
    bus, th = served
    vehicle = load_vehicle()
    wiring = wiring.with_devices(bus.ports())
    actuators = RoboClawActuators.open(wiring, vehicle, clock, serial_timeout_s=0.5)
    try:
        duties = {
            a: 0.1 * int(a.wheel) * (1 if a.kind is ActuatorKind.WHEEL else -1)
            for a in wiring.actuators
        }
        actuators.set_duties(duties)
        with th.lock:
            for actuator, duty in duties.items():
                assert bus.duty(actuator) == pytest.approx(duty, abs=1e-4), actuator
            for actuator in wiring.actuators:
                bus.set_feedback(actuator, 100 * int(actuator.wheel), -7, 0.25)
        feedback = actuators.read_feedback()
        cpr_wheel = vehicle.encoder.counts_per_motor_rev * vehicle.wheel_motor.gear_ratio
        for actuator, fb in feedback.items():
            assert fb.position_counts == 100 * int(actuator.wheel)
            assert fb.speed_counts_per_s == -7
            assert fb.current_a == pytest.approx(0.25)
        fl = feedback[Actuator.wheel_motor(Wheel.FRONT_LEFT)]
        assert fl.angle_rad == pytest.approx(200 / cpr_wheel * 2 * 3.141592653589793)
        health = actuators.read_health()
        assert len(health) == 4 and all(h.battery_v > 20.0 and not h.has_error for h in health)
        actuators.stop()
        with th.lock:
            assert all(bus.duty(a) == 0.0 for a in wiring.actuators)
    finally:
        actuators.close()


_DRIVER_PROCESS = textwrap.dedent(
    """
    import sys
    from companion.clock import MonotonicClock
    from companion.drivers.roboclaw_actuators import RoboClawActuators
    from companion.params import load_vehicle
    from companion.params.wiring import load_wiring

    clock = MonotonicClock()
    wiring = load_wiring(ports_file=sys.argv[1])
    actuators = RoboClawActuators.open(wiring, load_vehicle(), clock, serial_timeout_s=0.5)
    duties = {a: 0.3 for a in wiring.actuators}
    actuators.set_duties(duties)
    print("driving", flush=True)
    while True:  # a 50 Hz loop until killed
        clock.sleep_until(clock.now_s() + 0.02)
        actuators.set_duties(duties)
    """
)


@pytest.mark.sim
def test_killed_companion_stops_the_motors_within_the_serial_timeout(
    served: tuple[RoboClawBus, ServeThread], clock: MonotonicClock, tmp_path: Path
) -> None:
    bus, th = served
    ports_file = tmp_path / "ports.json"
    bus.write_ports_file(ports_file)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", _DRIVER_PROCESS, str(ports_file)],
        stdout=subprocess.PIPE,
        env=env,
        cwd=ROOT,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == b"driving"
        with th.lock:
            assert all(bus.duty(a) == pytest.approx(0.3, abs=1e-3) for a in load_wiring().actuators)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        killed_s = clock.now_s()
        # Wait (bounded) until every unit has stopped its motors by itself.
        units = [bus.unit(port, 0x80) for port in bus.ports() if port != "knee_sensors"]
        while clock.now_s() - killed_s < 5.0:
            with th.lock:
                if all(u.timed_out for u in units):
                    break
            time.sleep(0.02)
        with th.lock:
            assert all(bus.duty(a) == 0.0 for a in load_wiring().actuators)
            for unit in units:
                assert unit.timed_out_at_s is not None, "a unit never timed out"
                # In the emulator's time: stopped 0.5 s after the last packet, not earlier.
                quiet_s = unit.timed_out_at_s - unit.last_valid_s
                assert 0.5 < quiet_s < 0.5 + 0.5
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


def test_overlapped_exchanges_recover_a_lost_reply_on_one_port(
    served: tuple[RoboClawBus, ServeThread], wiring: WiringParams, clock: MonotonicClock
) -> None:
    bus, th = served
    actuators = RoboClawActuators.open(
        wiring.with_devices(bus.ports()), load_vehicle(), clock, serial_timeout_s=0.5
    )
    try:
        with th.lock:
            for actuator in wiring.actuators:
                bus.set_feedback(actuator, 10 * int(actuator.wheel), 0, 0.0)
            bus.inject_fault("legs_rear", 0x80, UnitFault(silent=True, frames=1))
        feedback = actuators.read_feedback()
        assert {a: fb.position_counts for a, fb in feedback.items()} == {
            a: 10 * int(a.wheel) for a in wiring.actuators
        }
    finally:
        actuators.close()


def test_two_units_sharing_one_port(clock: MonotonicClock, tmp_path: Path) -> None:
    """Rear wheels on a second unit (0x81) on the front port: each unit answers its own."""
    data = yaml.safe_load((ROOT / "params" / "wiring.yaml").read_text())
    for key in ("wheel_1", "wheel_4"):
        data["actuators"][key].update(port="wheels_front", address=0x81)
    path = tmp_path / "wiring.yaml"
    path.write_text(yaml.safe_dump(data))
    wiring = replace(load_wiring(path), link=LINK)
    assert wiring.units()["wheels_front"] == [0x80, 0x81]
    vehicle = load_vehicle()
    with RoboClawBus(wiring, vehicle, clock) as bus, ServeThread(bus, clock.now_s) as th:
        port = PacketSerialPort(bus.ports()["wheels_front"], 115200, LINK, clock)
        try:
            assert RoboClaw(port, 0x81).read_version() == FIRMWARE_VERSION
            with pytest.raises(RoboClawTimeout):  # no unit 0x82 on a shared port
                RoboClaw(port, 0x82).read_status()
        finally:
            port.close()
        actuators = RoboClawActuators.open(
            wiring.with_devices(bus.ports()), vehicle, clock, serial_timeout_s=0.5
        )
        try:
            duties = {Actuator.wheel_motor(w): 0.1 * int(w) for w in Wheel}
            actuators.set_duties(duties)
            with th.lock:
                for actuator, duty in duties.items():
                    assert bus.duty(actuator) == pytest.approx(duty, abs=1e-4)
                assert bus.unit("wheels_front", 0x81).m1.duty == pytest.approx(0.1, abs=1e-4)
        finally:
            actuators.close()


def test_replies_left_unread_by_a_failed_round_are_not_taken_for_the_next(
    served: tuple[RoboClawBus, ServeThread], wiring: WiringParams, clock: MonotonicClock
) -> None:
    """A timeout on the first port of a round leaves the other ports' answers unread; the
    next exchange on each of them flushes its input first, so no reply of the failed round is
    read as the answer to the next."""
    bus, th = served
    no_retry = replace(wiring, link=replace(LINK, retries=0))
    actuators = RoboClawActuators.open(
        no_retry.with_devices(bus.ports()), load_vehicle(), clock, serial_timeout_s=0.5
    )
    try:
        first_port, first_address = next(iter(actuators._units))
        with th.lock:
            for actuator in wiring.actuators:
                bus.set_feedback(actuator, 10 * int(actuator.wheel), 0, 0.0)
            bus.inject_fault(first_port, first_address, UnitFault(silent=True, frames=1))
        with pytest.raises(RoboClawTimeout):
            actuators.read_feedback()
        time.sleep(0.05)  # every unread answer of that round is in its port's buffer now
        with th.lock:
            for actuator in wiring.actuators:
                bus.set_feedback(actuator, 1000 + int(actuator.wheel), 0, 0.0)
        feedback = actuators.read_feedback()
        assert {a: fb.position_counts for a, fb in feedback.items()} == {
            a: 1000 + int(a.wheel) for a in wiring.actuators
        }
    finally:
        actuators.close()


def test_crc16_matches_the_manuals_bitwise_routine() -> None:
    from companion.drivers.packet_serial import _crc16_bitwise, crc16

    rng = __import__("random").Random(5)
    for _ in range(500):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        seed = rng.randrange(0x10000)
        assert crc16(data, seed) == _crc16_bitwise(data, seed)
