"""The cooperation service on real sockets: the drone's autopilot a pymavlink endpoint, the
rover as the companion sees it (`RoverView`); commands, targets on the wire, link loss.

The SITL tests (tests/test_coop_sitl*.py) run the same service inside the companion process.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from pymavlink import mavutil
from test_link_support import free_udp_port

from companion.clock import ManualClock
from companion.coop.core import Behaviour, VehicleFix
from companion.coop.link import VehicleLink
from companion.coop.params import CoopParams
from companion.coop.service import (
    MAV_CMD_COOP,
    MAV_CMD_DO_FOLLOW,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_UNSUPPORTED,
    CoopCommand,
    CoopService,
    RoverOrder,
    RoverView,
)
from companion.frames import GeoPoint, geodetic_from_ned
from companion.mission.fence import Fence

HOME = GeoPoint(50.8660, 20.6280, 260.0)
P = CoopParams()
ROVER = VehicleFix(0.0, 0.0)


class Drone:
    """The drone's autopilot endpoint: only what the service reads, in wire units."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=2, source_component=1
        )
        self.got: list[Any] = []

    def tell(self, t_s: float, north_m: float, east_m: float, height_m: float) -> None:
        p = geodetic_from_ned(north_m, east_m, -height_m, HOME)
        m = self.conn.mav
        m.heartbeat_send(2, 3, 1 | 128, 5, 4)  # QUADROTOR, ArduPilot, LOITER
        m.global_position_int_send(
            round(t_s * 1000), round(p.lat_deg * 1e7), round(p.lon_deg * 1e7),
            round(p.alt_m * 1000), round(height_m * 1000), 0, 0, 0, 0,
        )  # fmt: skip

    def read(self) -> None:
        while (msg := self.conn.recv_msg()) is not None:
            if msg.get_type() != "BAD_DATA":
                self.got.append(msg)

    def of(self, kind: str) -> list[Any]:
        return [m for m in self.got if m.get_type() == kind]


@pytest.fixture
def rig() -> Iterator[tuple[CoopService, Drone, ManualClock, list[str]]]:
    port = free_udp_port()
    clock = ManualClock()
    said: list[str] = []
    link = VehicleLink("drone", f"udpin:127.0.0.1:{port}", 2, 1, 191, clock, 6)
    service = CoopService(P, link, clock, lambda _sev, text: said.append(text))
    drone = Drone(port)
    try:
        yield service, drone, clock, said
    finally:
        service.close()
        drone.conn.close()


def _settle(until: Callable[[], bool], *read: Callable[[], object]) -> None:
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        for r in read:
            r()
        if until():
            return
        time.sleep(0.005)
    raise AssertionError("timed out")


def _tick(service: CoopService, drone: Drone, clock: ManualClock, t_s: float) -> RoverOrder | None:
    """The drone tells its position at t_s; one service tick then, the rover at home."""
    clock.set(t_s)
    drone.tell(t_s, 40.0, 0.0, 10.0)
    _settle(lambda: service.drone.position_t_s == t_s, service.drone.poll)
    return service.tick(RoverView(t_s, HOME, ROVER, True, Fence()))


def test_commands_start_and_stop_behaviours_with_the_protocols_results(rig: Any) -> None:
    service, drone, clock, said = rig
    assert service.command(MAV_CMD_COOP, CoopCommand.MEET_MIDPOINT) == MAV_RESULT_DENIED
    assert said == ["coop: meet_midpoint refused: no drone link"]
    _tick(service, drone, clock, 1.0)
    cases = [
        (MAV_CMD_DO_FOLLOW, 2, MAV_RESULT_ACCEPTED, Behaviour.ROVER_FOLLOWS_DRONE),
        (MAV_CMD_COOP, 3, MAV_RESULT_ACCEPTED, Behaviour.DRONE_FOLLOWS_ROVER),
        (MAV_CMD_COOP, 1, MAV_RESULT_ACCEPTED, Behaviour.MEET_MIDPOINT),
        (MAV_CMD_COOP, 2, MAV_RESULT_ACCEPTED, Behaviour.MEET_MIN_TIME),
        (MAV_CMD_DO_FOLLOW, 7, MAV_RESULT_DENIED, Behaviour.MEET_MIN_TIME),
        (MAV_CMD_COOP, 5, MAV_RESULT_UNSUPPORTED, Behaviour.MEET_MIN_TIME),
        (MAV_CMD_COOP, math.nan, MAV_RESULT_UNSUPPORTED, Behaviour.MEET_MIN_TIME),
        (MAV_CMD_DO_FOLLOW, 0, MAV_RESULT_ACCEPTED, Behaviour.OFF),
        (MAV_CMD_COOP, 0, MAV_RESULT_ACCEPTED, Behaviour.OFF),  # stopping nothing: fine
    ]
    for command, p1, result, behaviour in cases:
        assert service.command(command, p1) == result, (command, p1)
        assert service.behaviour is behaviour
    assert "coop: meet_midpoint stopped: switching to meet_min_time; rover holds" in said
    assert said[-1] == "coop: meet_min_time stopped: by command; rover holds"


def test_the_drones_target_on_the_wire_and_the_rovers_as_an_order(rig: Any) -> None:
    service, drone, clock, _ = rig
    _tick(service, drone, clock, 1.0)
    assert service.command(MAV_CMD_COOP, CoopCommand.MEET_MIN_TIME) == MAV_RESULT_ACCEPTED
    order = _tick(service, drone, clock, 1.2)
    assert order is not None and not order.hold
    assert order.target_ne_m == pytest.approx((40.0 / 11.0, 0.0), abs=0.01)  # degE7 rounding
    _settle(lambda: bool(drone.of("SET_POSITION_TARGET_GLOBAL_INT")), drone.read)
    d = drone.of("SET_POSITION_TARGET_GLOBAL_INT")[-1]
    assert (d.target_system, d.target_component, d.coordinate_frame) == (2, 1, 6)
    assert d.type_mask & 0b111 == 0b111 and d.type_mask & 0b111000 == 0  # velocity alone
    assert math.hypot(d.vx, d.vy) == pytest.approx(P.vehicles.drone_speed_mps)
    assert d.vx < 0.0  # toward the rover, south
    _settle(lambda: any(m.command == 176 for m in drone.of("COMMAND_LONG")), drone.read)
    mode = next(m for m in drone.of("COMMAND_LONG") if m.command == 176)
    assert mode.param2 == 4  # ArduCopter GUIDED asked for
    beats = [m for m in drone.of("HEARTBEAT") if m.get_srcComponent() == 191]
    assert beats and beats[0].type == 6  # the companion is the drone's ground station
    # Between updates no new order: the target stands.
    clock.set(1.25)
    assert service.tick(RoverView(1.25, HOME, ROVER, True, Fence())) is None


def test_drone_silent_past_its_timeout_stops_holds_the_rover_and_says_so(rig: Any) -> None:
    service, drone, clock, said = rig
    _tick(service, drone, clock, 1.0)
    assert service.command(MAV_CMD_COOP, CoopCommand.MEET_MIDPOINT) == MAV_RESULT_ACCEPTED
    assert _tick(service, drone, clock, 1.2) is not None
    t = 1.2 + P.link.drone_timeout_s + 0.15  # the drone says nothing more
    clock.set(t)
    order = service.tick(RoverView(t, HOME, ROVER, True, Fence()))
    assert order == RoverOrder(None, True)
    assert service.behaviour is Behaviour.OFF
    assert said[-1] == "coop: meet_midpoint stopped: drone link lost; rover holds"


def test_rover_link_lost_stops_the_behaviour_too(rig: Any) -> None:
    service, drone, clock, said = rig
    _tick(service, drone, clock, 1.0)
    assert service.command(MAV_CMD_DO_FOLLOW, 2) == MAV_RESULT_ACCEPTED
    _tick(service, drone, clock, 1.2)
    order = None
    for k in range(1, 10):  # the autopilot link down: no rover position
        t = 1.2 + 0.1 * k
        clock.set(t)
        drone.tell(t, 40.0, 0.0, 10.0)
        order = service.tick(RoverView(t, HOME, None, False, Fence())) or order
    assert service.behaviour is Behaviour.OFF and order == RoverOrder(None, True)
    assert said[-1] == "coop: rover_follows_drone stopped: rover link lost; rover holds"
