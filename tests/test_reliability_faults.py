"""Faults and failsafes of the bridge side (issue 11): RoboClaw faults injected under the
companion's driver end in bounded retries and a typed error, bad inputs are refused with the
state kept, the GCS failsafe puts the autopilot in HOLD, and the summary the benchmark prints
is counted by running the checks."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav
from test_sitl_support import HOME, REPO, free_udp_port, start_bridge, stop_bridge

sys.path.insert(0, str(REPO / "tools"))
import reliability

HOLD, MANUAL = 4, 0  # ArduPilot Rover custom modes


def test_roboclaw_faults_end_in_bounded_retries_and_typed_errors_then_recover() -> None:
    counts = reliability.roboclaw_faults()
    assert counts.injected == 6
    assert counts.survived == counts.injected and counts.crashes == 0


def test_bad_mission_files_items_and_parameters_are_refused_and_nothing_is_kept() -> None:
    counts = reliability.bad_inputs()
    corpus = [p for p in reliability.BAD_MISSIONS.iterdir() if p.suffix in (".plan", ".waypoints")]
    assert len(corpus) >= 30
    assert counts.injected == len(corpus) + 4 + 3
    assert counts.survived == counts.injected
    assert counts.crashes == 0 and counts.data_lost == 0


@pytest.mark.sim
@pytest.mark.timeout(120)
def test_summary_is_counted_by_running_the_checks() -> None:
    summary = reliability.reliability_summary(quick=True)
    assert set(summary) == {
        "faults_injected",
        "faults_survived",
        "bad_inputs",
        "bad_inputs_refused",
        "fuzz_frames",
        "crashes",
        "data_lost",
    }
    assert summary["fuzz_frames"] == 4 * 2000
    assert summary["faults_survived"] == summary["faults_injected"] == 6
    assert summary["bad_inputs_refused"] == summary["bad_inputs"] > 1000
    assert summary["crashes"] == 0 and summary["data_lost"] == 0


# --- the GCS failsafe ---------------------------------------------------------------------------


@pytest.fixture
def bridge_gcs(tmp_path: Path) -> Iterator[mavutil.mavfile]:
    gcs = free_udp_port()
    log = tmp_path / "bridge.log"
    process = start_bridge(log, gcs, "--home", ",".join(str(v) for v in HOME))
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{gcs}", source_system=255, source_component=190
    )
    try:
        assert conn.wait_heartbeat(timeout=15) is not None
        conn.target_system, conn.target_component = 1, 1
        yield conn
    finally:
        conn.close()
        stop_bridge(process, log)


class Gcs:
    """A ground station's loop: heartbeats at 2 Hz (or none), everything received kept."""

    def __init__(self, conn: mavutil.mavfile) -> None:
        self.conn = conn
        self.texts: list[str] = []
        self.mode: int | None = None
        self.armed = False
        self._next_hb = 0.0

    def run(self, seconds: float, heartbeats: bool = True, until: str | None = None) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            now = time.monotonic()
            if heartbeats and now >= self._next_hb:
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self._next_hb = now + 0.5
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
                if until is not None and until in msg.text:
                    return True
            elif msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.mode = msg.custom_mode
                self.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        return until is None


@pytest.mark.sim
@pytest.mark.timeout(90)
def test_gcs_link_lost_switches_to_hold_and_stays_there_when_it_returns(
    bridge_gcs: mavutil.mavfile,
) -> None:
    conn, gcs = bridge_gcs, Gcs(bridge_gcs)
    conn.param_set_send("FS_GCS_ENABLE", 1, mavutil.mavlink.MAV_PARAM_TYPE_INT8)
    gcs.run(1.0)
    for _ in range(10):  # arm once the receiver has a fix
        conn.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        gcs.run(1.0)
        if gcs.armed:
            break
    assert gcs.armed
    conn.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, MANUAL, 0, 0, 0, 0, 0)
    gcs.run(3.0)  # heartbeats flowing: longer than FS_TIMEOUT (1.5 s), no failsafe
    assert gcs.mode == MANUAL and not any("Failsafe" in t for t in gcs.texts)
    assert gcs.run(10.0, heartbeats=False, until="Failsafe: GCS heartbeat lost")
    gcs.run(1.5, heartbeats=False)
    assert gcs.mode == HOLD and gcs.armed  # ArduPilot FS_ACTION 2: Hold, still armed
    assert gcs.run(5.0, until="GCS Failsafe Cleared")
    gcs.run(2.0)
    assert gcs.mode == HOLD  # no automatic return to the mode before the failsafe
