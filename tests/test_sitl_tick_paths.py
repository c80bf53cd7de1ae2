"""The bridge's shortcuts on the lockstep tick give what the long way gives, exactly.

- the PyBullet plant's shaft rates (read every physics step by the motor model) are the rates
  its `truth()` reports;
- the emulated RoboClaw's precomputed reply layouts and CRC seeds frame a reply as the
  driver's codec (`companion.drivers.packet_serial.reply_frame`) does;
- the bus ticks its units only when simulated time, a packet or the plant's feedback moved:
  a run of serves with the skips ends in the very state of one that ticks at every serve.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import select
import struct
import termios
import time
import tty

import pytest

from companion.clock import ManualClock
from companion.drivers.packet_serial import WRITE_PAYLOAD_BYTES, Cmd, reply_frame, write_frame
from companion.geometry import Wheel
from companion.params import load_named, load_vehicle
from companion.params.wiring import Actuator, load_wiring
from sitl_bridge.params import SimParams
from sitl_bridge.physics import PyBulletPlant
from sitl_bridge.roboclaw import RoboClawBus
from sitl_bridge.roboclaw.unit import _READERS, _reply_frame

WHEEL_2 = Actuator.wheel_motor(Wheel.FRONT_LEFT)  # wheels_front 0x80 M1


def test_shaft_rates_are_the_rates_truth_reports() -> None:
    v = load_vehicle()
    with PyBulletPlant(v, load_named("sim/sim.yaml", SimParams)) as plant:
        wheel_nm = {w: 2.0 if w.is_left else -1.0 for w in Wheel}
        leg_nm = {w: 0.5 * int(w) - 1.0 for w in Wheel}
        moved = 0.0
        for _ in range(120):
            plant.step(plant.dt_s, wheel_nm, leg_nm)
            spin, hip = plant.shaft_rates_radps()
            t = plant.truth()
            assert spin == [t.wheels[w].spin_rate_radps for w in Wheel]
            assert hip == [t.legs[w].alpha_rate_radps for w in Wheel]
            moved = max(moved, max(abs(x) for x in spin), max(abs(x) for x in hip))
        assert moved > 0.1  # the rates compared were not all zero


def test_reply_layouts_frame_as_the_driver_codec() -> None:
    rng = random.Random(5)
    reads = [c for c in Cmd if c not in WRITE_PAYLOAD_BYTES]
    assert set(_READERS) == set(reads)  # every read command has a layout
    for _ in range(2000):
        address, command = rng.randint(0x80, 0x87), rng.choice(reads)
        data = rng.randbytes(rng.randint(0, 32))
        assert _reply_frame(address, command, data) == reply_frame(address, command, data)


def _client(bus: RoboClawBus) -> int:
    fd = os.open(bus.ports()["wheels_front"], os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)
    return fd


def _wait_until_waiting(bus: RoboClawBus, n: int) -> None:
    """Until the `n` bytes just written wait whole at the bus's end: a pty hands bytes on
    asynchronously, and a packet served in two halves would move it a serve later."""
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        for fd in bus.fds():
            waiting = struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]
            if waiting >= n:
                return
        select.select(bus.fds(), [], [], 0.001)
    raise AssertionError(f"{n} bytes written never arrived")


def _channel_state(bus: RoboClawBus, units: dict[str, list[int]]) -> list[tuple[float, ...]]:
    out: list[tuple[float, ...]] = []
    for port, addresses in units.items():
        for a in addresses:
            u = bus.unit(port, a)
            for ch in (u.m1, u.m2):
                out.append((ch.duty, ch.ramp_qpps, ch.integral, ch.target_qpps))
            out.append((float(u.timed_out), u.last_valid_s))
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_skipped_unit_ticks_change_nothing(seed: int) -> None:
    """Two buses fed the same packets and feedback at the same times: one serves as the
    bridge does (ticks skipped), the other has every unit ticked after every serve too."""
    rng = random.Random(seed)
    wiring, vehicle = load_wiring(), load_vehicle()
    qpps = wiring.speed_control.wheel_qpps
    units = {port: list(addresses) for port, addresses in wiring.units().items()}
    with (
        RoboClawBus(wiring, vehicle, ManualClock()) as lean,
        RoboClawBus(wiring, vehicle, ManualClock()) as full,
    ):
        fds = [_client(lean), _client(full)]
        try:
            for bus, fd in zip((lean, full), fds, strict=True):
                frame = write_frame(0x80, Cmd.SET_SERIAL_TIMEOUT, bytes((3,)))
                os.write(fd, frame)
                _wait_until_waiting(bus, len(frame))
            t_s = 0.0
            for _ in range(400):
                t_s += 0.02 if rng.random() < 0.3 else 0.0  # a tick, or another serve in one
                target = rng.randint(-qpps, qpps)
                frame = rng.choice(
                    [
                        write_frame(0x80, Cmd.SPEED_M1M2, struct.pack(">ii", target, -target)),
                        write_frame(
                            0x80, Cmd.SPEED_ACCEL_M1M2, struct.pack(">Iii", 20000, target, 0)
                        ),
                        None,  # no packet this serve
                    ]
                )
                speed = rng.randint(-qpps, qpps) if rng.random() < 0.5 else None
                for bus, fd in zip((lean, full), fds, strict=True):
                    if frame is not None:
                        os.write(fd, frame)
                        _wait_until_waiting(bus, len(frame))
                    if speed is not None:
                        bus.set_feedback(WHEEL_2, 0, speed, 0.0)
                    bus.serve(t_s)
                for port, addresses in units.items():
                    for a in addresses:
                        full.unit(port, a).tick(t_s)  # the long way: every unit, every serve
                for fd in fds:
                    with contextlib.suppress(BlockingIOError):
                        os.read(fd, 4096)  # the replies, not compared here
                assert _channel_state(lean, units) == _channel_state(full, units)
            assert any(state[0] != 0.0 for state in _channel_state(lean, units))  # the PID ran
        finally:
            for fd in fds:
                os.close(fd)
