"""The cooperation in the companion's loop (companion.runtime.coop_binding) on real sockets: the
companion's autopilot link to a pymavlink autopilot (which also relays a GCS, as ArduPilot
routes component 191's traffic), the drone link to a pymavlink drone; commands and their
COMMAND_ACK, the rover's GUIDED target and modes, the autopilot's echo, a GCS taking over.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_coop_service import HOME, Drone
from test_link_support import Peer, free_udp_port

from companion.clock import ManualClock
from companion.coop.core import Behaviour
from companion.coop.link import VehicleLink
from companion.coop.params import CoopParams
from companion.coop.service import (
    MAV_CMD_COOP,
    MAV_CMD_DO_FOLLOW,
    MAV_RESULT_ACCEPTED,
    CoopCommand,
)
from companion.frames import geodetic_from_ned
from companion.gcs.registry import ParamRegistry
from companion.link.autopilot import AutopilotLink
from companion.link.modes import Mode
from companion.mission.fence import Fence
from companion.mission.goal import GoalKind
from companion.params import defaults, params_dir
from companion.runtime.app import Runtime
from companion.runtime.behaviour import GuidedTarget
from companion.runtime.coop_binding import RuntimeCoop
from companion.runtime.cores import tuning_sets
from companion.runtime.nav import NavState
from companion.runtime.params import LinkParams

GCS = (255, 190)


class Rig:
    def __init__(self) -> None:
        port, drone_port = free_udp_port(), free_udp_port()
        self.autopilot_port = port
        self.clock = ManualClock()
        self.link = AutopilotLink(f"udpin:127.0.0.1:{port}", defaults(LinkParams), self.clock, 1.5)
        self.autopilot = Peer(f"udpout:127.0.0.1:{port}", 1, 1)
        self.said: list[str] = []
        drone_link = VehicleLink("drone", f"udpin:127.0.0.1:{drone_port}", 2, 1, 191, self.clock, 6)
        self.coop = RuntimeCoop(CoopParams(), drone_link, self.clock, 1)
        self.coop.bind(self.link, lambda _severity, text: self.said.append(text))
        self.drone = Drone(drone_port)
        self.passed: list[Any] = []  # messages the runtime's GUIDED input would see

    def poll(self) -> None:
        """Read the autopilot link as the runtime does, for a short while."""
        end = time.monotonic() + 0.05
        while time.monotonic() < end:
            for msg in self.link.poll():
                if self.coop.on_message(msg):
                    self.passed.append(msg)
            time.sleep(0.002)

    def as_gcs(self, send: Any) -> None:
        """Send from the GCS's ids through the autopilot (its routing keeps the source)."""
        mav = self.autopilot.mav
        mav.srcSystem, mav.srcComponent = GCS
        try:
            send(mav)
        finally:
            mav.srcSystem, mav.srcComponent = 1, 1

    def tick(self, t_s: float, mode: Mode, target: GuidedTarget | None) -> GuidedTarget | None:
        self.clock.set(t_s)
        self.drone.tell(t_s, 40.0, 0.0, 10.0)
        end = time.monotonic() + 2.0
        while self.coop.service is not None and time.monotonic() < end:
            self.coop.service.drone.poll()
            if self.coop.service.drone.position_t_s == t_s:
                break
            time.sleep(0.002)
        nav = NavState(t_s, True, 0.0, 0.0)
        return self.coop.tick(t_s, nav, HOME, mode, Fence(), target)

    def modes_asked(self) -> list[float]:
        self.autopilot.drain()
        return [m.param2 for m in self.autopilot.seen if m.get_type() == "COMMAND_LONG"]

    def close(self) -> None:
        self.coop.close()
        self.link.close()
        self.autopilot.close()
        self.drone.conn.close()


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig()
    r.autopilot.mav.heartbeat_send(10, 3, 1 | 128, 15, 4)  # ArduPilot Rover, armed, GUIDED
    for _ in range(100):
        r.poll()
        if r.link.connected:
            break
    try:
        yield r
    finally:
        r.close()


def test_the_cooperation_command_to_component_191_is_acked_to_the_gcs_and_not_passed_on(
    rig: Rig,
) -> None:
    rig.tick(1.0, Mode.GUIDED, None)
    code = float(CoopCommand.MEET_MIN_TIME)
    rig.as_gcs(lambda mav: mav.command_long_send(1, 191, MAV_CMD_COOP, 0, code, 0, 0, 0, 0, 0, 0))
    rig.poll()
    ack = rig.autopilot.wait("COMMAND_ACK", lambda m: m.command == MAV_CMD_COOP)
    assert ack.result == MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == GCS
    assert (ack.get_srcSystem(), ack.get_srcComponent()) == (1, 191)
    assert rig.coop.service is not None and rig.coop.service.behaviour is Behaviour.MEET_MIN_TIME
    assert not [m for m in rig.passed if m.get_type() == "COMMAND_LONG"]
    # The same command to the autopilot itself is not ours: passed on, not answered here.
    rig.as_gcs(lambda mav: mav.command_long_send(1, 1, MAV_CMD_COOP, 0, 0, 0, 0, 0, 0, 0, 0))
    rig.poll()
    assert [m for m in rig.passed if m.get_type() == "COMMAND_LONG"]
    assert rig.coop.service.behaviour is Behaviour.MEET_MIN_TIME


def test_a_meeting_drives_the_companions_own_target_and_a_stop_holds(rig: Rig) -> None:
    rig.tick(1.0, Mode.HOLD, None)
    service = rig.coop.service
    assert service is not None
    assert service.command(MAV_CMD_COOP, CoopCommand.MEET_MIN_TIME) == MAV_RESULT_ACCEPTED
    target = rig.tick(1.2, Mode.HOLD, None)
    assert target is not None and target.set_t_s == 1.2
    assert (target.north_m, target.east_m) == pytest.approx((40.0 / 11.0, 0.0), abs=0.01)
    time.sleep(0.05)
    assert 15.0 in rig.modes_asked()  # GUIDED asked of the rover's autopilot
    # The autopilot's echo of its own (stale) target is not the runtime's while we drive.
    p = geodetic_from_ned(-5.0, 0.0, 0.0, HOME)
    rig.autopilot.mav.position_target_global_int_send(
        0, 5, 0b1111_1111_1000, round(p.lat_deg * 1e7), round(p.lon_deg * 1e7), 0.0,
        0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    rig.poll()
    assert not [m for m in rig.passed if m.get_type() == "POSITION_TARGET_GLOBAL_INT"]
    # Between updates the target stands; a stop clears it and asks for HOLD.
    assert rig.tick(1.25, Mode.GUIDED, target) is target
    assert service.command(MAV_CMD_COOP, CoopCommand.STOP) == MAV_RESULT_ACCEPTED
    assert rig.tick(1.3, Mode.GUIDED, target) is None
    time.sleep(0.05)
    assert rig.modes_asked()[-1] == 4.0  # HOLD
    assert rig.said[-1] == "coop: meet_min_time stopped: by command; rover holds"


def test_following_drives_through_an_aim_point_at_the_follow_speed_into_the_runtimes_goal(
    rig: Rig,
) -> None:
    rig.tick(1.0, Mode.GUIDED, None)
    service = rig.coop.service
    assert service is not None
    assert service.command(MAV_CMD_DO_FOLLOW, 2.0) == MAV_RESULT_ACCEPTED
    target = rig.tick(1.2, Mode.GUIDED, None)  # the drone 40 m north, hovering
    f = rig.coop.params.follow
    assert target is not None and not target.stop_at_target
    assert (target.north_m, target.east_m) == pytest.approx((f.aim_distance_m, 0.0), abs=0.01)
    assert target.speed_mps == rig.coop.params.vehicles.rover_speed_mps
    # The runtime drives it as a DRIVE goal at that speed, not stopping there even when near.
    nav = NavState(1.2, True, target.north_m - 0.1, 0.0)
    goal = Runtime._drive_to((target.north_m, target.east_m), nav, 0.3, 0.5, False)
    assert goal.kind is GoalKind.DRIVE and goal.speed_mps == 0.3 and not goal.stop_at_target
    goal = Runtime._drive_to((target.north_m, target.east_m), nav, 0.3, 0.5)
    assert goal.kind is GoalKind.HOLD  # a point to stop at, within the acceptance radius


def test_follow_parameters_set_from_a_gcs_apply_at_the_next_tick(rig: Rig, tmp_path: Path) -> None:
    shutil.copytree(params_dir(), tmp_path / "params")
    registry = ParamRegistry(
        tuning_sets(tmp_path / "params"), tmp_path / "params", tmp_path / "overrides.yaml"
    )
    assert "coop" in registry and registry.entry("CO_FOL_AIM_DISTA") is not None
    rig.coop.bind(
        rig.link, lambda _severity, text: rig.said.append(text), lambda: registry.get("coop")
    )
    rig.tick(1.0, Mode.GUIDED, None)
    service = rig.coop.service
    assert service is not None
    assert service.command(MAV_CMD_DO_FOLLOW, 2.0) == MAV_RESULT_ACCEPTED
    target = rig.tick(1.2, Mode.GUIDED, None)  # the drone 40 m north, hovering
    assert target is not None and target.north_m == pytest.approx(1.0, abs=0.01)
    registry.set("CO_FOL_AIM_DISTA", 2.5)  # as a PARAM_SET from a ground station lands
    target = rig.tick(1.4, Mode.GUIDED, None)
    assert target is not None and target.north_m == pytest.approx(2.5, abs=0.01)
    assert rig.coop.params.follow.aim_distance_m == 2.5


def test_a_gcs_target_to_the_companion_takes_over_from_a_behaviour(rig: Rig) -> None:
    rig.tick(1.0, Mode.GUIDED, None)
    service = rig.coop.service
    assert service is not None
    assert service.command(MAV_CMD_COOP, CoopCommand.MEET_MIDPOINT) == MAV_RESULT_ACCEPTED
    rig.tick(1.2, Mode.GUIDED, None)
    p = geodetic_from_ned(3.0, 4.0, 0.0, HOME)
    rig.as_gcs(
        lambda mav: mav.set_position_target_global_int_send(
            0, 1, 191, 6, 0b1101_1111_1000, round(p.lat_deg * 1e7), round(p.lon_deg * 1e7),
            0.0, 0, 0, 0, 0, 0, 0, 0, 0,
        )
    )  # fmt: skip
    rig.poll()
    assert service.behaviour is Behaviour.OFF
    assert rig.said[-1] == "coop: meet_midpoint stopped: a GCS target takes over"
    assert [m for m in rig.passed if m.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"]
    # The GCS's target stands: no hold order follows, and nothing drives it any more.
    gcs_target = GuidedTarget(3.0, 4.0, 1.2)
    for k in range(1, 4):
        assert rig.tick(1.2 + 0.1 * k, Mode.GUIDED, gcs_target) is gcs_target


def test_the_command_line_sends_the_command_and_reports_the_companions_ack(
    rig: Rig, capsys: pytest.CaptureFixture[str]
) -> None:
    from companion.coop.cli import main

    rig.tick(1.0, Mode.GUIDED, None)
    url = f"udpout:127.0.0.1:{rig.autopilot_port}"
    result: list[int] = []
    thread = threading.Thread(
        target=lambda: result.append(main(["drone_follows_rover", "--url", url, "--timeout", "5"]))
    )
    thread.start()
    end = time.monotonic() + 8.0
    while thread.is_alive() and time.monotonic() < end:
        rig.poll()
    thread.join(timeout=1.0)
    assert result == [0]
    assert "drone_follows_rover: ACCEPTED" in capsys.readouterr().out
    assert rig.coop.service is not None
    assert rig.coop.service.behaviour is Behaviour.DRONE_FOLLOWS_ROVER
