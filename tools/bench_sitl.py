"""Benchmark figures over the wire: MAVSDK mission upload, the SITL end-to-end runner.

Mission upload: the bridge (`python -m sitl_bridge.cli`, planar plant, real-time clock) on
free loopback UDP ports; MAVSDK's MissionRaw uploads a 500-item mission and downloads it back
(the verification), timed; then, in the same process against the same bridge, a minimal
pymavlink client runs the same MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT /
MISSION_ACK exchange both ways as the baseline (the protocol's own cost with nothing on top).

SITL: `tools/sitl_mission.py --json` on the thesis mission with the PyBullet plant and the
companion in lockstep, once with perfect sensors and truth, once with realistic sensors and
the EKF. When the runner is not in the tree, its keys stay null and the reason is given.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from sitl_bridge.process import interrupt

__all__ = ["mission_upload", "sitl_runs"]

REPO = Path(__file__).resolve().parents[1]
HOME = (50.8660, 20.6280, 260.0)
ITEMS = 500
TIMEOUT_S = 120.0
SITL_TIMEOUT_S = 900.0
MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def _bridge(gcs_port: int) -> Iterator[subprocess.Popen[bytes]]:
    companion = _free_udp_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl_bridge.cli",
            "--clock",
            "realtime",
            "--gcs",
            f"udpout:127.0.0.1:{gcs_port}",
            "--companion",
            f"udpout:127.0.0.1:{companion}",
            "--mission-capacity",
            str(ITEMS + 10),
            "--home",
            ",".join(str(v) for v in HOME),
        ],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        yield proc
    finally:
        interrupt(proc)


def _points(n: int) -> list[tuple[int, int, float]]:
    lat0, lon0, _ = HOME
    return [
        (round((lat0 + 1.3e-5 * i) * 1e7), round((lon0 - 0.7e-5 * (i % 40)) * 1e7), float(i % 3))
        for i in range(n)
    ]


def _mavsdk_upload(port: int, n: int) -> tuple[float, int]:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync

    items = [
        MissionItem(
            i,
            MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            MAV_CMD_NAV_WAYPOINT,
            int(i == 0),
            1,
            0.0,
            2.0,
            0.0,
            math.nan,
            x,
            y,
            z,
            0,
        )
        for i, (x, y, z) in enumerate(_points(n))
    ]

    async def main() -> tuple[float, int]:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://0.0.0.0:{port}")
            system = await mavsdk.first_autopilot(timeout_s=20.0)
            if system is None:
                raise RuntimeError("MAVSDK found no autopilot on the bridge's GCS link")
            mission = MissionRawAsync(system)
            t0 = time.perf_counter()
            await mission.upload_mission(items)
            back = await mission.download_mission()
            elapsed = time.perf_counter() - t0
            same = sum(
                1
                for a, b in zip(items, back, strict=False)
                if (a.seq, a.command) == (b.seq, b.command) and abs(a.x - b.x) <= 2
            )
            return elapsed, same

    return asyncio.run(asyncio.wait_for(main(), timeout=TIMEOUT_S))


def _recv(conn: Any, kind: list[str], deadline: float) -> Any:
    while time.perf_counter() < deadline:
        msg = conn.recv_match(type=kind, blocking=True, timeout=0.5)
        if msg is not None and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
            return msg
    raise TimeoutError(f"no {kind} from the autopilot")


def _pymavlink_upload(port: int, n: int) -> tuple[float, int]:
    """The bare protocol both ways, one request at a time (no retries needed on loopback)."""
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=254, source_component=190
    )
    try:
        conn.wait_heartbeat(timeout=20)
        mav = conn.mav
        points = _points(n)
        deadline = time.perf_counter() + TIMEOUT_S
        t0 = time.perf_counter()
        mav.mission_count_send(1, 1, n, 0)
        while True:
            msg = _recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], deadline)
            if msg.get_type() == "MISSION_ACK":
                if msg.type != 0:
                    raise RuntimeError(f"upload refused: MAV_MISSION_RESULT {msg.type}")
                break
            x, y, z = points[msg.seq]
            mav.mission_item_int_send(
                1,
                1,
                msg.seq,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                MAV_CMD_NAV_WAYPOINT,
                int(msg.seq == 0),
                1,
                0.0,
                2.0,
                0.0,
                math.nan,
                x,
                y,
                z,
                0,
            )
        mav.mission_request_list_send(1, 1, 0)
        count = _recv(conn, ["MISSION_COUNT"], deadline).count
        same = 0
        for seq in range(count):
            mav.mission_request_int_send(1, 1, seq, 0)
            item = _recv(conn, ["MISSION_ITEM_INT"], deadline)
            same += int(item.seq == seq and abs(item.x - points[seq][0]) <= 2)
        mav.mission_ack_send(1, 1, 0, 0)
        return time.perf_counter() - t0, same
    finally:
        conn.close()


def mission_upload(quick: bool) -> dict[str, object]:
    n = 100 if quick else ITEMS
    out: dict[str, object] = {"items": n}
    port = _free_udp_port()
    with _bridge(port):
        seconds, same = _mavsdk_upload(port, n)
        out["seconds"] = seconds
        out["verified_items"] = same
        base_port = _free_udp_port()
    with _bridge(base_port):
        base, base_same = _pymavlink_upload(base_port, n)
    out["pymavlink_seconds"] = base
    out["pymavlink_verified_items"] = base_same
    out["ratio_to_pymavlink"] = seconds / base if base > 0 else None
    return out


SITL_KEYS = (
    "completed",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "final_error_m",
    "max_abs_pitch_deg",
    "max_abs_roll_deg",
    "estimate_rms_error_m",
)


def _last_line(text: bytes) -> str:
    lines = [ln.strip() for ln in text.decode(errors="replace").splitlines() if ln.strip()]
    return lines[-1][:160] if lines else "no output"


def sitl_runs(
    quick: bool, run_dir: Path | None = None
) -> tuple[dict[str, dict[str, object] | None], str | None]:
    """The thesis mission end to end, both sensor set-ups; with the reason for any missing.

    Each run's directory (logs, tlog, run log, report) is kept under `run_dir` when given.
    Skipped with `--quick`: one end-to-end run (three processes, PyBullet, the upload) takes
    longer than the quick budget on its own."""
    runs: dict[str, dict[str, object] | None] = {"perfect": None, "realistic": None}
    runner = REPO / "tools" / "sitl_mission.py"
    if not runner.exists():
        return runs, "tools/sitl_mission.py is not in the tree"
    if quick:
        return runs, "end-to-end runs skipped with --quick"
    setups = {
        "perfect": ["--sensors", "perfect", "--state-source", "truth"],
        "realistic": ["--sensors", "realistic", "--state-source", "ekf"],
    }
    reasons = []
    with tempfile.TemporaryDirectory() as tmp:
        base = run_dir or Path(tmp)
        base.mkdir(parents=True, exist_ok=True)
        for name, extra in setups.items():
            report = base / f"{name}.json"
            cmd = [
                sys.executable,
                str(runner),
                str(REPO / "missions" / "thesis_goal.plan"),
                "--physics",
                "pybullet",
                "--start-yaw-deg",
                "180",
                "--seed",
                "1",
                "--run-dir",
                str(Path(tmp) / name),
                "--no-progress",
                *extra,
                "--json",
                str(report),
            ]
            try:
                done = subprocess.run(cmd, cwd=REPO, capture_output=True, timeout=SITL_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                reasons.append(f"{name}: the runner took over {SITL_TIMEOUT_S:.0f} s")
                continue
            if not report.exists():
                reasons.append(
                    f"{name}: the runner wrote no report (exit {done.returncode}: "
                    f"{_last_line(done.stderr or done.stdout)})"
                )
                continue
            data = json.loads(report.read_text())
            runs[name] = {k: data.get(k) for k in SITL_KEYS}
            if data.get("completed") is not True:
                reasons.append(
                    f"{name}: the mission did not complete in {data.get('sim_time_s')} s "
                    f"of simulated time (see {base / name})"
                )
    return runs, "; ".join(reasons) or None
