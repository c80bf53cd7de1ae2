"""Shared by the SITL client tests: a running bridge per flavour, a GCS client, MAVProxy's console.

No tests here; the fixture is imported by the modules that use it.
"""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil

from sitl_bridge.process import interrupt

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared" / "missions-real"
CAPACITY = 60
HOME = (50.8660, 20.6280, 260.0)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_bridge(
    log: Path, gcs_port: int, *options: str, companion_port: int | None = None
) -> subprocess.Popen[bytes]:
    """The bridge on the planar plant and the real-time clock (the protocol tests' set-up), its
    GCS link sent to `gcs_port`, its output in `log`; `options` are further CLI options."""
    companion = companion_port if companion_port is not None else free_udp_port()
    argv = [sys.executable, "-m", "sitl_bridge.cli", "--physics", "planar", "--clock", "realtime"]
    argv += ["--gcs", f"udpout:127.0.0.1:{gcs_port}"]
    argv += ["--companion", f"udpout:127.0.0.1:{companion}", *options]
    with log.open("wb") as out:
        return subprocess.Popen(argv, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)


def start_lockstep_bridge(
    log: Path, gcs_port: int, companion_port: int, *options: str
) -> subprocess.Popen[bytes]:
    """`start_bridge` in lockstep with the companion link on `companion_port`, a 10 s lockstep
    timeout (a loaded host's slow start), and further `options`."""
    lockstep = ("--clock", "lockstep", "--lockstep-timeout", "10", *options)
    return start_bridge(log, gcs_port, *lockstep, companion_port=companion_port)


def stop_bridge(process: subprocess.Popen[bytes], log: Path) -> None:
    """SIGINT, as a user's Ctrl-C; killed after 10 s. The bridge must have logged no traceback."""
    interrupt(process)
    assert b"Traceback" not in log.read_bytes(), log.read_text()


@dataclass
class RunningBridge:
    flavour: str
    gcs_port: int
    companion_port: int
    process: subprocess.Popen[bytes]


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def bridge(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RunningBridge]:
    gcs, companion = free_udp_port(), free_udp_port()
    log = tmp_path_factory.mktemp("bridge") / "bridge.log"
    process = start_bridge(
        log,
        gcs,
        "--autopilot",
        request.param,
        "--mission-capacity",
        str(CAPACITY),
        "--seed",
        "3",
        "--home",
        ",".join(str(v) for v in HOME),
        companion_port=companion,
    )
    try:
        yield RunningBridge(request.param, gcs, companion, process)
    finally:
        stop_bridge(process, log)


def gcs_client(b: RunningBridge) -> mavutil.mavfile:
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{b.gcs_port}", source_system=255, source_component=190
    )
    conn.wait_heartbeat(timeout=10)
    conn.target_system, conn.target_component = 1, 1  # SPEC §13: set it yourself
    return conn


def wait(conn: mavutil.mavfile, kind: str | list[str], timeout: float = 5.0, **match: object):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=kind, blocking=True, timeout=0.2)
        if msg is not None and all(getattr(msg, k) == v for k, v in match.items()):
            return msg
    raise AssertionError(f"no {kind} {match} within {timeout} s")


class MavproxyConsole:
    """MAVProxy without a terminal (SPEC §13): commands on stdin, its console on stdout."""

    def __init__(self, master: str) -> None:
        mavproxy = Path(sys.executable).with_name("mavproxy.py")
        self.process = subprocess.Popen(
            [
                sys.executable,
                str(mavproxy),
                f"--master={master}",
                "--no-state",
                "--default-modules=wp,mode,arm,param",
            ],
            cwd=REPO,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        self.output = ""

    def send(self, command: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(command.encode() + b"\n")
        self.process.stdin.flush()

    def expect(self, text: str, timeout: float = 20.0) -> None:
        assert self.process.stdout is not None
        fd = self.process.stdout.fileno()
        deadline = time.monotonic() + timeout
        while text not in self.output:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise AssertionError(f"MAVProxy never printed {text!r}:\n{self.output}")
            chunk = os.read(fd, 65536)
            if not chunk:
                raise AssertionError(f"MAVProxy exited before {text!r}:\n{self.output}")
            self.output += chunk.decode(errors="replace")

    def close(self) -> None:
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.communicate()
