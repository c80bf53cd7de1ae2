"""The simulated drone on the wire: pymavlink against the bridge (`--drone`, `--clock fast`).

ArduCopter: GUIDED, arm, NAV_TAKEOFF, global and local position targets, velocity targets and
their timeout, NAV_LAND with auto-disarm, the GCS link-loss failsafe. PX4: OFFBOARD refused
until setpoints stream, AUTO.TAKEOFF to its default height then AUTO.LOITER, OFFBOARD lost
when they stop. Times are the drone's time_boot_ms (simulated).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil
from test_link_support import free_udp_port

from sitl_bridge.process import interrupt

pytestmark = pytest.mark.sim

REPO = Path(__file__).resolve().parents[1]
HOME = (50.8660, 20.6280, 260.0)
M_PER_DEG_LAT = 111_250.0  # at 50.9° N
GCS_PERIOD_WALL_S = 0.003  # our heartbeat and setpoint period: well inside any sim timeout


class Gcs:
    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.t_s = 0.0
        self.last: dict[str, Any] = {}
        self.texts: list[str] = []
        self.acks: list[tuple[int, int]] = []
        self.heartbeats = True
        self.stream: Callable[[], None] | None = None  # sent with each heartbeat

    def pump(self, until: Callable[[], bool], sim_s: float) -> bool:
        end = self.t_s + sim_s
        wall_end = time.monotonic() + 30.0
        next_hb = 0.0
        while time.monotonic() < wall_end:
            if time.monotonic() >= next_hb:
                if self.heartbeats:
                    self.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
                if self.stream is not None:
                    self.stream()
                next_hb = time.monotonic() + GCS_PERIOD_WALL_S
            msg = self.conn.recv_match(blocking=True, timeout=0.002)
            if msg is not None and msg.get_srcSystem() == 2:
                kind = msg.get_type()
                self.last[kind] = msg
                if hasattr(msg, "time_boot_ms"):
                    self.t_s = msg.time_boot_ms / 1000.0
                if kind == "STATUSTEXT":
                    self.texts.append(msg.text)
                if kind == "COMMAND_ACK":
                    self.acks.append((msg.command, msg.result))
            if until():
                return True
            if self.t_s > end:
                return False
        raise AssertionError("bridge silent")

    def command(self, command: int, *params: float) -> int:
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        n = len(self.acks)
        self.conn.mav.command_long_send(2, 1, command, 0, *p)
        assert self.pump(lambda: any(c == command for c, _ in self.acks[n:]), 5.0)
        return next(r for c, r in self.acks[n:] if c == command)

    @property
    def rel_alt_m(self) -> float:
        return float(self.last["GLOBAL_POSITION_INT"].relative_alt) / 1000.0

    @property
    def ne_m(self) -> tuple[float, float]:
        m = self.last["LOCAL_POSITION_NED"]
        return float(m.x), float(m.y)

    def mode(self) -> int:
        return int(self.last["HEARTBEAT"].custom_mode)

    def armed(self) -> bool:
        return bool(self.last["HEARTBEAT"].base_mode & 128)


@pytest.fixture
def drone(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Gcs]:
    port = free_udp_port()
    env = {**os.environ, "ANACLETO_PARAMS": str(REPO / "params")}
    with (tmp_path / "bridge.log").open("wb") as out:
        bridge = subprocess.Popen(
            [
                sys.executable, "-m", "sitl_bridge.cli", "--physics", "planar", "--clock", "fast",
                "--gcs", f"udpout:127.0.0.1:{free_udp_port()}",
                "--companion", f"udpout:127.0.0.1:{free_udp_port()}",
                "--drone", request.param, "--drone-url", f"udpout:127.0.0.1:{port}",
                "--home", ",".join(map(str, HOME)),
            ],
            cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
        )  # fmt: skip
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    try:
        gcs = Gcs(conn)
        assert gcs.pump(lambda: "HEARTBEAT" in gcs.last and "GLOBAL_POSITION_INT" in gcs.last, 10)
        yield gcs
    finally:
        conn.close()
        interrupt(bridge)
        assert "Traceback" not in (tmp_path / "bridge.log").read_text()


@pytest.mark.parametrize("drone", ["ardupilot"], indirect=True)
def test_arducopter_guided_takeoff_targets_land_and_disarm(drone: Gcs) -> None:
    hb = drone.last["HEARTBEAT"]
    assert (hb.type, hb.autopilot, hb.custom_mode) == (2, 3, 5)  # QUADROTOR, ArduPilot, LOITER
    assert drone.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 4  # takeoff disarmed: FAILED
    assert drone.command(176, 1, 4) == 0  # GUIDED
    assert drone.command(400, 1) == 0
    assert drone.command(22, 0, 0, 0, 0, 0, 0, 10.0) == 0
    assert drone.pump(lambda: abs(drone.rel_alt_m - 10.0) < 0.05, 20.0)
    # A global target 20 m east of home, 12 m up (GLOBAL_RELATIVE_ALT_INT, position only).
    lon = HOME[1] + 20.0 / (M_PER_DEG_LAT * math.cos(math.radians(HOME[0])))
    lat = HOME[0] + 40.0 / M_PER_DEG_LAT
    mask = 0b0000_1101_1111_1000
    drone.conn.mav.set_position_target_global_int_send(
        0, 2, 1, 6, mask, round(lat * 1e7), round(lon * 1e7), 12.0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    assert drone.pump(lambda: math.dist(drone.ne_m, (40.0, 20.0)) < 0.1, 30.0)
    assert drone.rel_alt_m == pytest.approx(12.0, abs=0.1)
    # A velocity target (LOCAL_NED, position ignored): moves, then stops after its timeout.
    t0 = drone.t_s
    drone.conn.mav.set_position_target_local_ned_send(
        0, 2, 1, 1, 0b0000_1101_1100_0111, 0, 0, 0, 0.0, 2.0, 0.0, 0, 0, 0, 0, 0
    )
    assert drone.pump(lambda: drone.last["LOCAL_POSITION_NED"].vy > 1.9, 5.0)
    assert drone.pump(lambda: abs(drone.last["LOCAL_POSITION_NED"].vy) < 0.01, 10.0)
    assert drone.t_s - t0 >= 3.0  # GUIDED's velocity timeout (params: 3 s)
    assert drone.command(21) == 0  # NAV_LAND
    assert drone.mode() == 9 or drone.pump(lambda: drone.mode() == 9, 2.0)
    assert drone.pump(lambda: not drone.armed(), 40.0)
    # Landed: within landed_alt_m (the disarm's HEARTBEAT may come before the next position).
    assert abs(drone.rel_alt_m) <= 0.05 or drone.pump(lambda: abs(drone.rel_alt_m) <= 0.05, 2.0)
    assert drone.last["EXTENDED_SYS_STATE"].landed_state == 1 or drone.pump(
        lambda: drone.last["EXTENDED_SYS_STATE"].landed_state == 1, 2.0
    )


@pytest.mark.parametrize("drone", ["ardupilot"], indirect=True)
def test_gcs_heartbeat_lost_in_flight_lands_and_says_so(drone: Gcs) -> None:
    drone.command(176, 1, 4)
    drone.command(400, 1)
    drone.command(22, 0, 0, 0, 0, 0, 0, 5.0)
    assert drone.pump(lambda: abs(drone.rel_alt_m - 5.0) < 0.1, 20.0)
    drone.heartbeats = False
    t0 = drone.t_s
    assert drone.pump(lambda: drone.mode() == 9, 10.0)  # LAND
    assert drone.t_s - t0 >= 5.0  # FS_GCS_TIMEOUT (params: 5 s)
    assert any("GCS Failsafe" in t for t in drone.texts)
    assert drone.last["HEARTBEAT"].system_status == 5  # CRITICAL
    assert drone.pump(lambda: not drone.armed(), 20.0)


@pytest.mark.parametrize("drone", ["px4"], indirect=True)
def test_px4_takeoff_offboard_needs_setpoints_and_holds_when_they_stop(drone: Gcs) -> None:
    hb = drone.last["HEARTBEAT"]
    assert (hb.type, hb.autopilot, hb.custom_mode) == (2, 12, (4 << 16) | (3 << 24))
    assert drone.command(400, 1) == 0
    assert drone.command(22, 0, 0, 0, 0, 0, 0, math.nan) == 0  # default height (2.5 m)
    assert drone.pump(lambda: drone.mode() == (4 << 16) | (3 << 24) and drone.rel_alt_m > 2.2, 20)
    assert drone.rel_alt_m == pytest.approx(2.5, abs=0.3)
    offboard = 6 << 16
    assert drone.command(176, 1, 6, 0) == 1  # TEMPORARILY_REJECTED: no setpoints yet

    def setpoint() -> None:
        drone.conn.mav.set_position_target_local_ned_send(
            0, 2, 1, 1, 0b0000_1101_1111_1000, 45.0, 5.0, -8.0, 0, 0, 0, 0, 0, 0, 0, 0
        )

    drone.stream = setpoint
    drone.pump(lambda: False, 0.5)
    assert drone.command(176, 1, 6, 0) == 0
    assert drone.pump(
        lambda: math.dist(drone.ne_m, (45.0, 5.0)) < 0.1 and abs(drone.rel_alt_m - 8.0) < 0.1, 30.0
    )
    assert drone.mode() == offboard
    drone.stream = None
    assert drone.pump(lambda: drone.mode() == (4 << 16) | (3 << 24), 5.0)
    assert any("Offboard" in t for t in drone.texts)
