"""Shared by the companion-side reliability tests: the bridge and the companion as processes,
the companion link through the lossy proxy (so it can be cut), and a pymavlink ground station.

No tests here.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav
from test_sitl_support import HOME, REPO, free_udp_port

sys.path.insert(0, str(REPO / "tools"))
from lossy_proxy import LossyProxy

from sitl_bridge.process import interrupt

M_PER_DEG_LAT = 111_250.0  # at 50.9° N
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(HOME[0]))
AUTO, HOLD = 10, 4  # ArduPilot Rover custom modes


@dataclass
class Heard:
    texts: list[tuple[float, int, str]] = field(default_factory=list)  # wall s, comp, text
    speeds: list[tuple[float, float]] = field(default_factory=list)  # wall s, ground speed m/s
    north_m: list[float] = field(default_factory=list)  # GLOBAL_POSITION_INT about HOME
    mode: int | None = None
    armed: bool = False
    current_seq: int = -1
    reached: list[int] = field(default_factory=list)
    requests: list[int] = field(default_factory=list)
    acks: list[int] = field(default_factory=list)


class GroundStation:
    """Receives everything in a thread; heartbeats at 1 Hz while `heartbeats` is set."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
        )
        self.heard = Heard()
        self.heartbeats = threading.Event()
        self.heartbeats.set()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if self.heartbeats.is_set() and now >= next_hb:
                with self._lock:
                    self.conn.mav.heartbeat_send(
                        mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0
                    )
                next_hb = now + 1.0
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            self._note(msg, now)

    def _note(self, msg: Any, now: float) -> None:
        h, kind, comp = self.heard, msg.get_type(), msg.get_srcComponent()
        if kind == "STATUSTEXT":
            h.texts.append((now, comp, msg.text))
        elif kind == "HEARTBEAT" and comp == 1:
            h.mode = msg.custom_mode
            h.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "GLOBAL_POSITION_INT":
            h.speeds.append((now, math.hypot(msg.vx, msg.vy) / 100.0))
            h.north_m.append((msg.lat * 1e-7 - HOME[0]) * M_PER_DEG_LAT)
        elif kind == "MISSION_CURRENT":
            h.current_seq = msg.seq
        elif kind == "MISSION_ITEM_REACHED" and msg.seq not in h.reached:
            h.reached.append(msg.seq)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            h.requests.append(msg.seq)
        elif kind == "MISSION_ACK":
            h.acks.append(msg.type)

    def send(self, fn: str, *args: Any) -> None:
        with self._lock:
            getattr(self.conn.mav, fn)(*args)

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send("command_long_send", 1, 1, command, 0, *p)

    def upload(
        self,
        points: list[tuple[float, float]],
        timeout_s: float = 20.0,
        mission_type: int = 0,
        command: int = 16,
        param1: float = 0.0,
    ) -> None:
        """An ArduPilot mission: item 0 home, then a waypoint per point (north, east m); or,
        with `mission_type` 1, fence items of `command` (param1 = vertex count)."""
        items = [(0.0, 0.0), *points] if mission_type == 0 else list(points)
        # udpin answers the last sender: nothing can be sent before the vehicle is heard.
        assert self.until(lambda: self.heard.mode is not None, 20.0), "no vehicle heartbeat"
        self.heard.acks.clear()
        self.heard.requests.clear()
        deadline = time.monotonic() + timeout_s
        sent: set[int] = set()
        next_count = 0.0
        while not self.heard.acks and time.monotonic() < deadline:
            if not sent and time.monotonic() >= next_count:
                self.send("mission_count_send", 1, 1, len(items), mission_type)  # until answered
                next_count = time.monotonic() + 1.0
            for seq in list(self.heard.requests):
                self.heard.requests.remove(seq)
                n, e = items[seq]
                lat = round((HOME[0] + n / M_PER_DEG_LAT) * 1e7)
                lon = round((HOME[1] + e / M_PER_DEG_LON) * 1e7)
                fence = mission_type != 0  # fence vertices: frame GLOBAL, param1 = count
                args = (seq, 0 if fence else 6, command, int(seq == 0 and not fence), 1)
                p = (param1, 0.0, 0.0, 0.0 if fence else math.nan)
                self.send("mission_item_int_send", 1, 1, *args, *p, lat, lon, 0.0, mission_type)
                sent.add(seq)
            time.sleep(0.01)
        assert self.heard.acks == [mav.MAV_MISSION_ACCEPTED], (self.heard.acks, sent)

    def until(self, predicate: Any, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.05)
        return False

    def speed_mps(self) -> float:
        return self.heard.speeds[-1][1] if self.heard.speeds else 0.0

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()


class Sitl:
    """Bridge (planar plant, real-time clock) and companion (real time) as processes; the
    companion link through a `LossyProxy` that can cut it."""

    def __init__(
        self,
        tmp: Path,
        loss: float = 0.0,
        bridge_args: tuple[str, ...] = (),
        companion_args: tuple[str, ...] = (),
    ) -> None:
        self.companion_args = companion_args
        self.tmp = tmp
        gcs_port, relay, self.companion_port = free_udp_port(), free_udp_port(), free_udp_port()
        self.ports_file = tmp / "ports.json"
        self.env = {**os.environ, "ANACLETO_PARAMS": str(REPO / "params")}
        self.proxy = LossyProxy(relay, ("127.0.0.1", self.companion_port), loss, 0.0, 3).start()
        with (tmp / "bridge.log").open("wb") as out:
            self.bridge = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "sitl_bridge.cli",
                    "--physics",
                    "planar",
                    "--clock",
                    "realtime",
                    "--gcs",
                    f"udpout:127.0.0.1:{gcs_port}",
                    "--companion",
                    f"udpout:127.0.0.1:{relay}",
                    "--ports-file",
                    str(self.ports_file),
                    "--seed",
                    "5",
                    "--home",
                    ",".join(map(str, HOME)),
                    *bridge_args,
                ],
                cwd=REPO,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=self.env,
            )
        self.companions: list[subprocess.Popen[bytes]] = []
        self.gcs = GroundStation(gcs_port)
        for _ in range(200):
            if self.ports_file.exists() and self.ports_file.stat().st_size:
                break
            time.sleep(0.05)
        self.start_companion()

    def start_companion(self) -> None:
        n = len(self.companions) + 1
        with (self.tmp / f"companion-{n}.log").open("wb") as out:
            self.companions.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "companion.cli",
                        "--autopilot",
                        f"udpin:127.0.0.1:{self.companion_port}",
                        "--ports-file",
                        str(self.ports_file),
                        "--log-dir",
                        str(self.tmp / "logs"),
                        "--state-dir",
                        str(self.tmp / "state"),
                        "--state-source",
                        "truth",
                        *self.companion_args,
                    ],
                    cwd=REPO,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=self.env,
                )
            )

    def kill_companion(self) -> None:
        self.companions[-1].kill()
        self.companions[-1].wait()

    def arm_auto(self) -> None:
        assert self.gcs.until(lambda: self.gcs.heard.mode is not None, 20)
        for _ in range(20):
            self.gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if self.gcs.until(lambda: self.gcs.heard.armed, 1.0):
                break
        assert self.gcs.heard.armed
        self.gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, AUTO)
        assert self.gcs.until(lambda: self.gcs.heard.mode == AUTO, 5)

    def run_log(self, n: int = 1) -> list[dict[str, str]]:
        path = self.tmp / "logs" / f"run-{n:03d}" / "run.csv"
        with path.open() as f:
            return list(csv.DictReader(f))

    def close(self) -> None:
        for p in reversed(self.companions):
            interrupt(p)
        interrupt(self.bridge)
        self.gcs.close()
        self.proxy.stop()
        for log in self.tmp.glob("*.log"):
            text = log.read_text()
            assert "Traceback" not in text, f"{log.name}:\n{text[-3000:]}"


def wheel_duties(row: dict[str, str]) -> list[float]:
    return [float(v) for k, v in row.items() if k.startswith("duty_wheel")]


def leg_duties(row: dict[str, str]) -> list[float]:
    return [float(v) for k, v in row.items() if k.startswith("duty_leg")]
