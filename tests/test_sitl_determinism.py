"""Lockstep determinism: a SITL run depends on its seed and simulated time, not on the host's load.

Three real processes, as `tools/sitl_mission.py` runs them: the bridge (PyBullet rover, lockstep,
RoboClaws on ptys), the companion (`--lockstep`, RoboClaw backend, truth state source), and this
test as the ground station. The ground station uploads a mission, arms and switches to AUTO while
the bridge holds simulated time at its first tick (`--lockstep-start hold`), before the companion
starts: so nothing that happens in wall time reaches the run. The same seeded run is made twice,
the second with CPU burners beside it on one core; the companion's run logs (every tick:
navigation state, mission progress, every duty, every internal signal, at 9 significant digits)
must be identical.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from test_link_support import free_udp_port

from companion.params import load_named
from companion.params.wiring import load_wiring
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.process import interrupt

pytestmark = pytest.mark.sim

REPO = Path(__file__).resolve().parents[1]
HOME = (50.8660, 20.6280, 260.0)
GOAL_DEG = (50.8660180, 20.6280284)  # 2 m north, 2 m east of home
R = mavutil.mavlink
SIM_S = 2.0  # simulated seconds of each run: the drop onto the wheels and the rotation
BURNERS = 2  # busy processes beside the second run, all on one core with the SITL processes
LOADED_CPU = 0  # the core the loaded run shares with its burners


def _on_cpu(cpu: int | None) -> Callable[[], None] | None:
    """A preexec_fn pinning the child to one core (None: where the scheduler likes)."""
    if cpu is None:
        return None
    return lambda: os.sched_setaffinity(0, {cpu})


@contextlib.contextmanager
def _burners(n: int, cpu: int) -> Iterator[list[subprocess.Popen[bytes]]]:
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", "while True: pass"],
            stdin=subprocess.DEVNULL,
            preexec_fn=_on_cpu(cpu),
        )
        for _ in range(n)
    ]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _params(target: Path) -> Path:
    """The tree's parameters, with the SITL serial reply timeout (as tools/sitl_setup.py
    writes it): a reply may wait for the CPU as long as the bridge waits for the companion."""
    shutil.copytree(REPO / "params", target)
    bridge = load_named("sim/bridge.yaml", BridgeParams, target)
    path = target / "wiring.yaml"
    timeout_s = min(1.0, bridge.clock.lockstep_timeout_s)
    text, n = re.subn(
        r"(?m)^(\s*reply_timeout_s:)\s*[0-9.e+-]+", rf"\g<1> {timeout_s}", path.read_text()
    )
    assert n == 1
    path.write_text(text)
    assert load_wiring(path).link.reply_timeout_s == timeout_s
    return target


def _wait(conn: mavutil.mavfile, kind: str, timeout_s: float, **match: object) -> object:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=kind, blocking=True, timeout=0.2)
        if msg is not None and all(getattr(msg, k) == v for k, v in match.items()):
            return msg
    raise AssertionError(f"no {kind} {match} within {timeout_s} s")


def _wait_time(gcs: mavutil.mavfile, t_s: float, procs: list[subprocess.Popen[bytes]]) -> None:
    deadline = time.monotonic() + 240.0
    while time.monotonic() < deadline:
        assert all(p.poll() is None for p in procs), "a SITL process stopped"
        msg = gcs.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
        if msg is not None and msg.time_boot_ms >= t_s * 1000.0:
            return
    raise AssertionError(f"simulated time did not reach {t_s} s")


def _prepare_vehicle(gcs: mavutil.mavfile) -> None:
    """Upload home + one waypoint, arm, AUTO: all while simulated time stands at t_1."""
    _wait(gcs, "HEARTBEAT", 30.0)
    gcs.mav.mission_count_send(1, 1, 2, 0)
    items = [(HOME[0], HOME[1]), GOAL_DEG]
    acked = False
    deadline = time.monotonic() + 20.0
    while not acked and time.monotonic() < deadline:
        msg = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == R.MAV_MISSION_ACCEPTED, msg
            acked = True
            continue
        lat, lon = items[msg.seq]
        gcs.mav.mission_item_int_send(
            1, 1, msg.seq, R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, R.MAV_CMD_NAV_WAYPOINT,
            0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 0.0, 0,
        )  # fmt: skip
    assert acked
    gcs.mav.command_long_send(1, 1, R.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0)
    _wait(gcs, "COMMAND_ACK", 10.0, command=R.MAV_CMD_COMPONENT_ARM_DISARM, result=0)
    gcs.mav.command_long_send(1, 1, R.MAV_CMD_DO_SET_MODE, 0, 1, 10, 0, 0, 0, 0, 0)  # AUTO
    _wait(gcs, "COMMAND_ACK", 10.0, command=R.MAV_CMD_DO_SET_MODE, result=0)


def _run(
    tmp: Path, seed: int, cpu: int | None = None, state_source: str = "truth", sim_s: float = SIM_S
) -> list[str]:
    """One run (its processes on core `cpu` if given): the companion's run log, its header
    and a row per tick."""
    params = _params(tmp / "params")
    env = {**os.environ, "ANACLETO_PARAMS": str(params)}
    gcs_port, companion_port = free_udp_port(), free_udp_port()
    ports = tmp / "ports.json"
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    bridge_log, companion_log = tmp / "bridge.log", tmp / "companion.log"
    procs: list[subprocess.Popen[bytes]] = []
    try:
        with bridge_log.open("wb") as out:
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "sitl_bridge.cli", "--physics", "pybullet",
                 "--clock", "lockstep", "--lockstep-start", "hold", "--seed", str(seed),
                 "--gcs", f"udpout:127.0.0.1:{gcs_port}",
                 "--companion", f"udpout:127.0.0.1:{companion_port}",
                 "--ports-file", str(ports), "--params-dir", str(params),
                 "--home", ",".join(map(str, HOME))],
                cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
                preexec_fn=_on_cpu(cpu),
            ))  # fmt: skip
        _prepare_vehicle(gcs)
        with companion_log.open("wb") as out:
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "companion.cli", "--lockstep",
                 "--autopilot", f"udpin:127.0.0.1:{companion_port}",
                 "--ports-file", str(ports), "--params", str(params),
                 "--log-dir", str(tmp / "logs"), "--state-dir", str(tmp / "state"),
                 "--state-source", state_source],
                cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
                preexec_fn=_on_cpu(cpu),
            ))  # fmt: skip
        # The bridge at t_k has had the companion's answer to tick k-1: once it is past SIM_S,
        # every tick compared has run. The companion stops first, its motors stopped on the
        # bridge's ptys.
        _wait_time(gcs, sim_s + 0.1, procs)
    finally:
        for p in reversed(procs):
            interrupt(p, 15.0)
        gcs.close()
    text = companion_log.read_text(errors="replace")
    assert "Traceback" not in text, text[-3000:]
    rows = (tmp / "logs" / "run-001" / "run.csv").read_text().splitlines()
    return rows


def test_a_seeded_run_is_the_same_on_a_loaded_host(tmp_path: Path) -> None:
    quiet = _run(tmp_path / "quiet", seed=7)
    # The loaded run: bridge, companion and burners share one core, so each process waits
    # for the others at every turn of the lockstep and of every serial exchange.
    with _burners(BURNERS, LOADED_CPU):
        loaded = _run(tmp_path / "loaded", seed=7, cpu=LOADED_CPU)
    header = quiet[0].split(",")
    assert header == loaded[0].split(",")
    ticks = round(SIM_S * 50)
    assert len(quiet) > ticks and len(loaded) > ticks
    column = {name: i for i, name in enumerate(header)}
    moving = [r.split(",") for r in quiet[1:ticks]]
    assert any(r[column["activity"]] == "mission" for r in moving)  # the mission ran
    assert max(abs(float(r[column["yaw_rad"]] or 0.0)) for r in moving) > 0.1  # it turned
    for k in range(1, ticks + 1):
        assert quiet[k] == loaded[k], f"tick {k} differs:\n{quiet[k]}\n{loaded[k]}"
    # Every tick in lockstep: the bridge never ran ahead of the companion (t_k = k T).
    times = [float(r.split(",")[column["t_s"]]) for r in loaded[1 : ticks + 1]]
    assert times == pytest.approx([0.02 * k for k in range(1, ticks + 1)], abs=1e-9)


EKF_SIM_S = 3.0  # the filter aligned, GPS, heading and odometry fused, the start gate reached


def test_a_seeded_run_on_the_companion_filter_is_the_same_on_a_loaded_host(
    tmp_path: Path,
) -> None:
    """The same with the bridge's realistic sensors (sensors.yaml) and the companion's own
    filter steering: every estimate is a function of the messages of the ticks up to it."""
    quiet = _run(tmp_path / "quiet", seed=3, state_source="ekf", sim_s=EKF_SIM_S)
    with _burners(BURNERS, LOADED_CPU):
        loaded = _run(
            tmp_path / "loaded", seed=3, cpu=LOADED_CPU, state_source="ekf", sim_s=EKF_SIM_S
        )
    header = quiet[0].split(",")
    assert header == loaded[0].split(",")
    ticks = round(EKF_SIM_S * 50)
    assert len(quiet) > ticks and len(loaded) > ticks
    column = {name: i for i, name in enumerate(header)}
    norths = {r.split(",")[column["north_m"]] for r in quiet[1:ticks]}
    assert len(norths) > ticks // 2  # the estimate moved with every tick's inputs
    for k in range(1, ticks + 1):
        assert quiet[k] == loaded[k], f"tick {k} differs:\n{quiet[k]}\n{loaded[k]}"
