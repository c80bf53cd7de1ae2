"""Issue 7's loop through the real wire: the companion levels the PyBullet rover over RoboClaws.

Three processes, as on the vehicle: the bridge (`--physics pybullet --clock lockstep`) with its
emulated RoboClaws and knee-sensor board on ptys, the companion (`--lockstep`, RoboClaw
backend, `--state-source truth`, i.e. SIM_STATE) and this test as a pymavlink ground station.
The companion reads hip encoders, knee pots and attitude over the wire, runs the suspension
and traction cores, and writes leg and wheel duties back; the plant's truth (ATTITUDE and
LOCAL_POSITION_NED on the GCS link are the plant's own) says whether the chassis stays level.

Armed and stopped the legs hold the ride height; in GUIDED to a point 3 m ahead the rover
drives at the competition's 0.5 m/s with |pitch|, |roll| ≤ 0.5° from the moment it is under
way until it reaches the target (issue 7; thesis: 1°), and the braking there stays within 1°.
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from test_sitl_support import free_udp_port

from companion.frames import GeoPoint, geodetic_from_ned
from companion.params import load_named
from companion.suspension import SuspensionParams
from sitl_bridge.process import interrupt

pytestmark = pytest.mark.sim

REPO = Path(__file__).resolve().parents[1]
HOME = GeoPoint(50.8660, 20.6280, 260.0)
ARDUPILOT_GUIDED = 15  # Rover custom mode
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
LEVEL_RAD = math.radians(0.5)  # issue 7: |pitch|, |roll| ≤ 0.5° while moving
STOP_RAD = math.radians(1.0)  # the thesis' bound, for the braking at the target
WALL_TIMEOUT_S = 90.0


@dataclass
class Gcs:
    conn: Any
    attitude: list[tuple[float, float, float]] = field(default_factory=list)  # t, roll, pitch
    local: list[tuple[float, float, float, float]] = field(default_factory=list)  # t, n, e, d
    speed: list[tuple[float, float]] = field(default_factory=list)  # t, ground speed
    armed: bool = False
    companion_seen: bool = False
    mode: int = -1
    t_s: float = 0.0

    def pump(self, wall_s: float = 0.05) -> None:
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(blocking=True, timeout=0.01)
            if msg is None:
                continue
            kind = msg.get_type()
            if msg.get_srcComponent() == 191 and kind == "HEARTBEAT":
                self.companion_seen = True  # forwarded by the bridge: the companion is up
            if msg.get_srcComponent() != 1:
                continue
            if kind == "ATTITUDE":
                self.t_s = msg.time_boot_ms / 1000.0
                self.attitude.append((self.t_s, msg.roll, msg.pitch))
            elif kind == "LOCAL_POSITION_NED":
                self.local.append((msg.time_boot_ms / 1000.0, msg.x, msg.y, msg.z))
                self.speed.append((msg.time_boot_ms / 1000.0, math.hypot(msg.vx, msg.vy)))
            elif kind == "HEARTBEAT":
                self.armed = bool(msg.base_mode & 128)
                self.mode = int(msg.custom_mode)

    def until(self, predicate: Any, what: str, procs: list[subprocess.Popen[bytes]]) -> None:
        deadline = time.monotonic() + WALL_TIMEOUT_S
        while not predicate():
            assert all(p.poll() is None for p in procs), f"a process exited waiting for {what}"
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.pump()

    def wait_sim(self, t_s: float, procs: list[subprocess.Popen[bytes]]) -> None:
        self.until(lambda: self.t_s >= t_s, f"simulated t = {t_s} s", procs)

    def command(self, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        self.conn.mav.command_long_send(1, 1, command, 0, *p)


@dataclass
class Run:
    gcs: Gcs
    procs: list[subprocess.Popen[bytes]]
    run_csv: Path


@pytest.fixture
def run(tmp_path: Path) -> Iterator[Run]:
    gcs_port, companion_port = free_udp_port(), free_udp_port()
    ports = tmp_path / "ports.json"
    # The tree's parameters, with a generous serial reply timeout: the emulated RoboClaws
    # share the CPU with the physics and the whole test run (a real unit answers in < 2 ms).
    params = tmp_path / "params"
    shutil.copytree(REPO / "params", params)
    wiring = params / "wiring.yaml"
    wiring.write_text(wiring.read_text().replace("reply_timeout_s: 0.02", "reply_timeout_s: 0.2"))
    env = {**os.environ, "ANACLETO_PARAMS": str(params)}
    procs: list[subprocess.Popen[bytes]] = []
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{gcs_port}", source_system=255, source_component=190
    )
    try:
        with (tmp_path / "bridge.log").open("wb") as out:
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "sitl_bridge.cli",
                        "--autopilot",
                        "ardupilot",
                        "--physics",
                        "pybullet",
                        "--clock",
                        "lockstep",
                        "--gcs",
                        f"udpout:127.0.0.1:{gcs_port}",
                        "--companion",
                        f"udpout:127.0.0.1:{companion_port}",
                        "--ports-file",
                        str(ports),
                        "--home",
                        f"{HOME.lat_deg},{HOME.lon_deg},{HOME.alt_m}",
                        "--seed",
                        "7",
                    ],
                    cwd=REPO,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=env,
                )
            )
        deadline = time.monotonic() + 30.0
        while not (ports.exists() and ports.stat().st_size):
            assert procs[0].poll() is None, (tmp_path / "bridge.log").read_text()
            assert time.monotonic() < deadline, "the bridge wrote no ports file"
            time.sleep(0.05)
        with (tmp_path / "companion.log").open("wb") as out:
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "companion.cli",
                        "--autopilot",
                        f"udpin:127.0.0.1:{companion_port}",
                        "--lockstep",
                        "--ports-file",
                        str(ports),
                        "--state-source",
                        "truth",
                        "--log-dir",
                        str(tmp_path / "logs"),
                        "--state-dir",
                        str(tmp_path / "state"),
                        "--params",
                        str(params),
                    ],
                    cwd=REPO,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=env,
                )
            )
        yield Run(Gcs(conn), procs, tmp_path / "logs" / "run-001" / "run.csv")
    finally:
        for p in reversed(procs):
            interrupt(p)
        conn.close()
        log = tmp_path / "companion.log"
        text = log.read_text() if log.exists() else ""
        assert "Traceback" not in text, text


def _between(samples: list[Any], t0: float, t1: float) -> list[Any]:
    return [s for s in samples if t0 <= s[0] < t1]


def _rows(path: Path, t0: float, t1: float) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if t0 <= float(r["t_s"]) < t1]


def test_companion_holds_ride_height_and_level_at_rest_and_while_driving(run: Run) -> None:
    gcs, procs = run.gcs, run.procs
    gcs.until(lambda: gcs.companion_seen, "the companion", procs)
    gcs.wait_sim(gcs.t_s + 1.0, procs)
    gcs.command(MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    gcs.until(lambda: gcs.armed, "armed", procs)
    t_arm = gcs.t_s
    # At rest, armed (HOLD): the legs lift the chassis from its springs to the ride height
    # (disarmed, the leg duties were zero and the chassis sat on its springs and stops).
    gcs.wait_sim(t_arm + 5.0, procs)
    rest_t0, rest_t1 = t_arm + 3.0, t_arm + 5.0

    gcs.command(MAV_CMD_DO_SET_MODE, 1.0, float(ARDUPILOT_GUIDED))
    gcs.until(lambda: gcs.mode == ARDUPILOT_GUIDED, "GUIDED", procs)
    here = gcs.local[-1]
    target = geodetic_from_ned(here[1] + 3.0, here[2], 0.0, HOME)  # 3 m north, ahead
    gcs.conn.mav.set_position_target_global_int_send(
        0,
        1,
        1,
        mavutil.mavlink.MAV_FRAME_GLOBAL_INT,
        0b0000_1111_1111_1000,  # position only
        round(target.lat_deg * 1e7),
        round(target.lon_deg * 1e7),
        0.0,
        *([0.0] * 8),
    )
    t_go = gcs.t_s
    gcs.until(lambda: any(v > 0.4 for t, v in _between(gcs.speed, t_go, 1e9)), "driving", procs)
    gcs.wait_sim(t_go + 8.0, procs)
    # The companion's log says when it drove and when it reached the target (goal drive ->
    # hold); the attitude is the plant's own, from the GCS link.
    log = _rows(run.run_csv, t_go, t_go + 8.0)
    driving = [float(r["t_s"]) for r in log if r["goal"] == "drive"]
    assert driving, "the companion drove to the GUIDED target"
    t_arrive = max(driving)
    moving = [t for t, v in _between(gcs.speed, t_go, t_arrive) if v > 0.2]
    assert len(moving) > 20 and t_arrive < t_go + 7.5, "drove at speed and arrived"

    params = load_named("tuning/suspension.yaml", SuspensionParams)
    rest = _between(gcs.attitude, rest_t0, rest_t1)
    drive = _between(gcs.attitude, moving[0], t_arrive)
    stop = _between(gcs.attitude, t_arrive, t_arrive + 2.0)
    worst_rest = max(max(abs(r), abs(p)) for _, r, p in rest)
    worst_drive = max(max(abs(r), abs(p)) for _, r, p in drive)
    worst_stop = max(max(abs(r), abs(p)) for _, r, p in stop)
    assert worst_rest <= LEVEL_RAD, f"at rest tilted {math.degrees(worst_rest):.2f}°"
    assert worst_drive <= LEVEL_RAD, f"driving tilted {math.degrees(worst_drive):.2f}°"
    # Arrival: the STOP manoeuvre brakes from 0.5 m/s at about 1.2 m/s²; the rock it leaves
    # stays within the thesis' own 1°.
    assert worst_stop <= STOP_RAD, f"stopping tilted {math.degrees(worst_stop):.2f}°"

    # Ride height, as the companion measures it through the wire (encoders and knee pots),
    # held at the target; the legs are working (not the springs alone).
    rows = _rows(run.run_csv, rest_t0, t_arrive + 2.0)
    assert rows, "the companion logged the run"
    heights = [float(r["ride_height_m"]) for r in rows]
    target_m = params.height.target_m
    assert max(abs(h - target_m) for h in heights) <= 0.01, (min(heights), max(heights))
    # The legs do the work (the weight's hip moment is tens of N m), through real duties.
    for leg in (1, 2, 3, 4):
        torque = [abs(float(r[f"leg_torque_{leg}_nm"])) for r in rows]
        assert sum(torque) / len(torque) > 3.0, leg
        assert any(abs(float(r[f"duty_leg_{leg}"])) > 0.01 for r in rows), leg
