"""One SITL session: the bridge and the companion as child processes, and a ground station.

The ground station is this process. It listens on the bridge's GCS endpoint with pymavlink,
writes every message it hears to a tlog (stamped with the simulation's own UNIX time, so a
replay runs at simulated pace), keeps the truth the emulated autopilot streams (LOCAL_POSITION_NED
and ATTITUDE are the plant's truth, sitl_bridge/mavlink/telemetry.py; BATTERY_STATUS the pack),
and relays the link to a MAVSDK client port while `tools/upload_mission.py` runs, exactly as
MAVProxy's `--out` would. Arming and the switch to AUTO are the MAVLink commands a GCS sends.

Child processes run in their own sessions (process groups): `close()` stops each group with
SIGINT, then SIGKILL after a grace period, and is registered with `atexit`, so neither Ctrl-C
nor an exception in the runner leaves a bridge or a companion behind.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from companion.clock import MonotonicClock
from companion.link.modes import Flavour, Mode, custom_mode_for

__all__ = ["GroundStation", "SessionError", "SitlProcesses", "TruthSample", "free_udp_port"]

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[1]
GCS_SYSID, GCS_COMPID = 255, 190  # a ground station's ids (MAVProxy, QGroundControl)
AUTOPILOT_COMPID = 1
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_RESULT_ACCEPTED = 0
# Message ids whose rate the ground station sets on its own link (common.xml).
MSG_ATTITUDE, MSG_LOCAL_POSITION_NED, MSG_BATTERY_STATUS = 30, 32, 147
MSG_RAW_IMU, MSG_HIGHRES_IMU = 27, 105
STATUSTEXT_LEN = 50  # characters in one STATUSTEXT


class SessionError(RuntimeError):
    """A child process that would not start, or a vehicle that would not answer."""


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass(frozen=True)
class TruthSample:
    t_s: float
    north_m: float
    east_m: float
    down_m: float
    vn_mps: float
    ve_mps: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    yaw_rate_radps: float


@dataclass
class Heard:
    """What the ground station has heard, in order of arrival (simulated time stamps)."""

    truth: list[TruthSample] = field(default_factory=list)
    battery: list[tuple[float, float, float]] = field(default_factory=list)  # t, V, A
    texts: list[tuple[float, int, int, str]] = field(default_factory=list)  # t, comp, sev, text
    reached: list[tuple[float, int]] = field(default_factory=list)  # t, seq
    # t of each MISSION_CURRENT saying MISSION_STATE_COMPLETE (streamed, so a lost one repeats)
    complete: list[float] = field(default_factory=list)
    acks: list[tuple[int, int]] = field(default_factory=list)  # command, result
    armed: bool = False
    custom_mode: int | None = None
    flavour: Flavour | None = None
    t_s: float = 0.0


class GroundStation:
    """pymavlink on the bridge's GCS endpoint: records, relays to MAVSDK, sends commands."""

    def __init__(
        self, gcs_port: int, tlog: Path, start_unix_time_s: float, relay_port: int
    ) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{gcs_port}",
            source_system=GCS_SYSID,
            source_component=GCS_COMPID,
            dialect="common",
        )
        self.relay = mavutil.mavlink_connection(f"udpout:127.0.0.1:{relay_port}", dialect="common")
        self.relay_port = relay_port
        self.relaying = threading.Event()
        self.heard = Heard()
        self._tlog: IO[bytes] = tlog.open("wb")
        self._unix0_s = start_unix_time_s
        self._attitude: Any = None
        self._chunks: dict[tuple[int, int], str] = {}
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self.failure: Exception | None = None
        self._thread = threading.Thread(target=self._run, name="gcs", daemon=True)
        self._thread.start()

    # --- receiving ----------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # reported by `check()` in the runner's thread
            log.exception("ground station stopped")
            self.failure = exc

    def check(self) -> None:
        """Raise SessionError if the receiving thread has died."""
        if self.failure is not None:
            raise SessionError(f"ground station link failed: {self.failure!r}")

    def _loop(self) -> None:
        while not self._stop.is_set():
            moved = self._pump_bridge()
            if self.relaying.is_set():
                msg = self.relay.recv_msg()
                if msg is not None and msg.get_type() != "BAD_DATA":
                    with self._send_lock:
                        self.conn.write(msg.get_msgbuf())
                    moved = True
            if not moved:
                self.conn.select(0.005)

    def _pump_bridge(self) -> bool:
        moved = False
        for _ in range(200):
            msg = self.conn.recv_msg()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            moved = True
            buf = msg.get_msgbuf()
            stamp_us = round((self._unix0_s + self.heard.t_s) * 1e6)
            self._tlog.write(struct.pack(">Q", stamp_us) + bytes(buf))
            if self.relaying.is_set():
                self.relay.write(buf)
            self._note(msg)
        return moved

    def _note(self, msg: Any) -> None:
        h = self.heard
        kind = msg.get_type()
        if msg.get_srcSystem() != 1:
            return
        comp = msg.get_srcComponent()
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None and comp == AUTOPILOT_COMPID:
            h.t_s = max(h.t_s, boot_ms / 1000.0)
        if comp == AUTOPILOT_COMPID and kind == "ATTITUDE":
            self._attitude = msg
        elif comp == AUTOPILOT_COMPID and kind == "LOCAL_POSITION_NED" and self._attitude:
            a = self._attitude
            h.truth.append(
                TruthSample(
                    msg.time_boot_ms / 1000.0,
                    msg.x,
                    msg.y,
                    msg.z,
                    msg.vx,
                    msg.vy,
                    a.roll,
                    a.pitch,
                    a.yaw,
                    a.yawspeed,
                )
            )
        elif kind == "BATTERY_STATUS" and comp == AUTOPILOT_COMPID:
            volts = msg.voltages[0] / 1000.0 if msg.voltages[0] != 65535 else float("nan")
            amps = msg.current_battery / 100.0 if msg.current_battery >= 0 else float("nan")
            h.battery.append((h.t_s, volts, amps))
        elif kind == "STATUSTEXT":
            self._statustext(msg, comp)
        elif kind == "MISSION_ITEM_REACHED" and comp == AUTOPILOT_COMPID:
            h.reached.append((h.t_s, int(msg.seq)))
        elif kind == "MISSION_CURRENT" and comp == AUTOPILOT_COMPID:
            if getattr(msg, "mission_state", 0) == mavutil.mavlink.MISSION_STATE_COMPLETE:
                h.complete.append(h.t_s)
        elif kind == "COMMAND_ACK":
            h.acks.append((int(msg.command), int(msg.result)))
        elif kind == "HEARTBEAT" and comp == AUTOPILOT_COMPID:
            h.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
            h.custom_mode = int(msg.custom_mode)
            ardupilot = msg.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            h.flavour = Flavour.ARDUPILOT if ardupilot else Flavour.PX4

    def _statustext(self, msg: Any, comp: int) -> None:
        """Join MAVLink 2 chunks (same non-zero `id`, rising `chunk_seq`) as a GCS does; a
        chunk shorter than the field ends the text."""
        text, text_id = str(msg.text), int(getattr(msg, "id", 0))
        key = (comp, text_id)
        if text_id == 0:
            self.heard.texts.append((self.heard.t_s, comp, int(msg.severity), text))
            return
        joined = self._chunks.get(key, "") + text
        if len(text) < STATUSTEXT_LEN:
            self._chunks.pop(key, None)
            self.heard.texts.append((self.heard.t_s, comp, int(msg.severity), joined))
        else:
            self._chunks[key] = joined

    # --- sending ------------------------------------------------------------------------------

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        with self._send_lock:
            self.conn.mav.command_long_send(1, AUTOPILOT_COMPID, command, 0, *p)

    def acked(self, command: int) -> int | None:
        for cmd, result in reversed(self.heard.acks):
            if cmd == command:
                return result
        return None

    def set_stream(self, message_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL on this link (rate 0: off)."""
        interval_us = -1.0 if rate_hz <= 0.0 else 1e6 / rate_hz
        self.command(MAV_CMD_SET_MESSAGE_INTERVAL, message_id, interval_us)

    def arm(self) -> None:
        self.command(MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def set_mode(self, flavour: Flavour, mode: Mode) -> None:
        custom = custom_mode_for(flavour, mode)
        if flavour is Flavour.PX4:
            main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
            self.command(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        else:
            self.command(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)

    def in_mode(self, flavour: Flavour, mode: Mode) -> bool:
        return self.heard.custom_mode == custom_mode_for(flavour, mode)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._tlog.close()
        self.conn.close()
        self.relay.close()


class SitlProcesses:
    """The child processes of a run, each in its own process group, stopped on every exit."""

    def __init__(self, logs_dir: Path, grace_s: float) -> None:
        self.logs_dir = logs_dir
        self.grace_s = grace_s
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._files: list[IO[bytes]] = []
        atexit.register(self.close)

    def start(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> None:
        out = (self.logs_dir / f"{name}.log").open("wb")
        self._files.append(out)
        log.debug("%s: %s", name, " ".join(argv))
        self.procs[name] = subprocess.Popen(
            argv,
            cwd=REPO,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
            start_new_session=True,  # its own process group: Ctrl-C here reaches it only by us
        )

    def run(self, name: str, argv: list[str], timeout_s: float) -> int:
        """A short-lived child (the upload tool), waited for; its output in `name`.log."""
        self.start(name, argv)
        proc = self.procs[name]
        try:
            return proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._stop(proc)
            raise SessionError(f"{name} did not finish within {timeout_s:g} s") from None

    def exited(self) -> str | None:
        """The name of a long-running child that has exited, if one has."""
        for name in ("bridge", "companion"):
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is not None:
                return name
        return None

    def log_tail(self, name: str, chars: int = 2000) -> str:
        path = self.logs_dir / f"{name}.log"
        return path.read_text(errors="replace")[-chars:] if path.exists() else ""

    def _stop(self, proc: subprocess.Popen[bytes]) -> None:
        if proc.poll() is not None:
            return
        clock = MonotonicClock()
        for sig in (signal.SIGINT, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, sig)
            deadline = clock.now_s() + self.grace_s
            while clock.now_s() < deadline and proc.poll() is None:
                clock.sleep_until(clock.now_s() + 0.02)
            if proc.poll() is not None:
                break
        proc.wait()
        # Anything the child started in its group goes with it.
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)

    def close(self) -> None:
        # The companion first: its last act is zero duty to the motors, then the bridge.
        for name in sorted(self.procs, key=lambda n: n != "companion"):
            self._stop(self.procs[name])
        for f in self._files:
            f.close()
        self._files.clear()
        atexit.unregister(self.close)


def python() -> str:
    return sys.executable
