"""A SITL session of the rover–drone cooperation: the bridge with its drone, the companion with
its drone link, and a ground station in this process.

Real processes and sockets: the bridge (`python -m sitl_bridge.cli`, planar rover, lockstep, a
simulated ArduCopter or PX4 multicopter as system 2), the companion (`python -m companion.cli
--lockstep --drone-url ...`), which runs the cooperation, and a ground station (pymavlink,
system 255) on the bridge's GCS endpoint and on the drone's link. The drone's link goes through
a relay process (`sitl_bridge.drone.relay`): the bridge's drone endpoint to the companion and
to the ground station (as mavlink-router shares one radio); `Relay.cut()` drops the companion's
side only, so the ground station still sees the drone. The rendezvous benchmark
(tools/bench_rendezvous.py) and the cooperation SITL tests (tests/test_coop_sitl*.py) run on
it. Wall-clock reads here only guard against a stalled simulation; every figure is in
simulated time.
"""

from __future__ import annotations

import math
import os
import re
import select
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.clock import ManualClock, MonotonicClock
from companion.coop.link import VehicleLink
from companion.coop.params import CoopParams
from companion.coop.service import MAV_CMD_COOP, CoopCommand
from companion.frames import GeoPoint, geodetic_from_ned
from companion.link.modes import Flavour
from companion.params import load_named
from companion.wire_units import degE7_from_deg
from sitl_bridge.process import interrupt

__all__ = [
    "HOME",
    "CoopSitl",
    "Relay",
    "SessionError",
    "SimTimeClock",
    "coop_sitl",
    "free_udp_port",
    "met_figures",
]

REPO = Path(__file__).resolve().parents[2]


class SessionError(RuntimeError):
    """The session cannot go on: a process failed, a vehicle did not answer or obey."""


HOME = (50.8660, 20.6280, 260.0)
WALL_LIMIT_S = 60.0  # wall time for the processes to come up
STALL_WALL_S = 20.0  # wall time without simulated time moving: the simulation stalled
GCS_SYSID, GCS_COMPONENT = 255, 190
COMPANION = (1, 191)
MAV_TYPE_GCS = 6
STATUSTEXT_LEN = 50
MISSION_REPLIES = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
MAV_MISSION_TYPE_FENCE = 1
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
MET = re.compile(r"coop: met in ([0-9.]+) s, ([0-9.]+) m apart")


class Relay:
    """The drone's radio shared by the companion and the test's GCS (`sitl_bridge.drone.relay`,
    a process of its own); `cut()` drops everything to and from the companion for good."""

    def __init__(self, bridge_url: str, companion_url: str, gcs_url: str) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-m", "sitl_bridge.drone.relay", bridge_url, companion_url, gcs_url],
            cwd=REPO,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )
        self.last_time_boot_s = 0.0  # of the last drone message passed to the companion

    def cut(self) -> None:
        """Cut the companion's side; `last_time_boot_s` is then the drone's last word to it."""
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(b"cut\n")
        self.process.stdin.flush()
        ready, _, _ = select.select([self.process.stdout], [], [], WALL_LIMIT_S)
        answer = self.process.stdout.readline().decode().split() if ready else []
        if len(answer) != 2 or answer[0] != "cut":
            raise SessionError(f"the drone relay did not confirm the cut: {answer}")
        self.last_time_boot_s = float(answer[1])

    def close(self) -> None:
        if self.process.stdin is not None:
            self.process.stdin.close()
        interrupt(self.process)


class SimTimeClock(ManualClock):
    """Follows the rover autopilot's time_boot_ms: the bridge's simulated time."""

    def follow(self, time_boot_s: float | None) -> None:
        if time_boot_s is not None and time_boot_s > self.now_s():
            self.set(time_boot_s)


@dataclass
class CoopSitl:
    rover: VehicleLink  # the GCS's view of the rover (bridge GCS endpoint)
    drone: VehicleLink  # the GCS's view of the drone (through the relay)
    clock: SimTimeClock
    relay: Relay
    params: CoopParams
    run_dir: Path  # the companion's run log
    texts: list[tuple[float, str]] = field(default_factory=list)  # the companion's STATUSTEXT
    acks: list[tuple[int, int]] = field(default_factory=list)  # (command, result) to us
    companion_seen: bool = False
    _next_heartbeat_s: float = -math.inf
    _chunks: dict[int, str] = field(default_factory=dict)
    _wall: MonotonicClock = field(default_factory=MonotonicClock)  # the stall guard only
    mission_replies: list[Any] = field(default_factory=list)  # the rover autopilot's

    @property
    def reference(self) -> GeoPoint | None:
        return self.rover.home

    def pump(self) -> None:
        for link in (self.rover, self.drone):
            for msg in link.poll():
                src = (msg.get_srcSystem(), msg.get_srcComponent())
                if src == (1, 1) and msg.get_type() in MISSION_REPLIES:
                    self.mission_replies.append(msg)
                if src != COMPANION:
                    continue
                kind = msg.get_type()
                if kind == "HEARTBEAT":
                    self.companion_seen = True
                elif kind == "STATUSTEXT":
                    self._statustext(msg)
                elif kind == "COMMAND_ACK" and msg.target_system == GCS_SYSID:
                    self.acks.append((msg.command, msg.result))
        self.clock.follow(self.rover.time_boot_s)
        now = self.clock.now_s()
        if now >= self._next_heartbeat_s:
            self.rover.send_heartbeat()
            self.drone.send_heartbeat()
            if self.rover.home is None:
                self.rover.request_home()
            self._next_heartbeat_s = now + 1.0

    def _statustext(self, msg: Any) -> None:
        """A text, its chunks joined (MAVLink 2: one `id`, a short last chunk)."""
        text_id = getattr(msg, "id", 0)
        if text_id == 0:
            self.texts.append((self.clock.now_s(), msg.text))
            return
        self._chunks[text_id] = self._chunks.get(text_id, "") + msg.text
        if len(msg.text) < STATUSTEXT_LEN:
            self.texts.append((self.clock.now_s(), self._chunks.pop(text_id)))

    def run_until(self, done: Callable[[], bool], sim_s: float) -> None:
        """Serve the GCS until `done()` or `sim_s` more simulated seconds."""
        end = self.clock.now_s() + sim_s
        # Stalled: simulated time stood still this long (a loaded host only slows it down).
        last_t_s, stall_end = self.clock.now_s(), self._wall.now_s() + STALL_WALL_S
        while not done() and self.clock.now_s() < end:
            if self.clock.now_s() > last_t_s:
                last_t_s, stall_end = self.clock.now_s(), self._wall.now_s() + STALL_WALL_S
            elif self._wall.now_s() > stall_end:
                raise SessionError(f"SITL stalled at {last_t_s:.2f} s simulated")
            self.pump()
            fds = [f for f in (self.rover.fileno(), self.drone.fileno()) if f]
            select.select(fds, [], [], 0.002)

    def wait(self, sim_s: float) -> None:
        self.run_until(lambda: False, sim_s)

    def command(self, command: int, param1: float) -> int:
        """COMMAND_LONG to the companion; the result of its COMMAND_ACK."""
        n = len(self.acks)
        for _ in range(5):
            self.rover.command(command, param1, component=COMPANION[1])
            self.run_until(lambda: len(self.acks) > n, 0.5)
            answered = [r for c, r in self.acks[n:] if c == command]
            if answered:
                return answered[0]
        raise AssertionError(f"no COMMAND_ACK for {command} from the companion")

    def coop(self, code: CoopCommand) -> int:
        return self.command(MAV_CMD_COOP, float(code))

    def upload_fence_circle(self, centre_ne_m: tuple[float, float], radius_m: float) -> None:
        """A keep-in circle as the rover autopilot's fence (the fence plan type, one item), by
        the mission protocol as a GCS uploads it; the companion downloads it from there."""
        ref = self.reference
        assert ref is not None
        centre = geodetic_from_ned(*centre_ne_m, 0.0, ref)
        mav = self.rover.mav
        n = len(self.mission_replies)
        for _ in range(5):
            mav.mission_count_send(1, 1, 1, MAV_MISSION_TYPE_FENCE)
            self.run_until(lambda: len(self.mission_replies) > n, 1.0)
            if len(self.mission_replies) > n:
                break
        while True:
            replies = self.mission_replies[n:]
            if any(m.get_type() == "MISSION_ACK" for m in replies):
                ack = next(m for m in replies if m.get_type() == "MISSION_ACK")
                if ack.type != 0:
                    raise RuntimeError(f"fence upload refused: MISSION_ACK type {ack.type}")
                return
            if not replies:
                raise RuntimeError("the autopilot did not answer the fence upload")
            n = len(self.mission_replies)
            mav.mission_item_int_send(
                1, 1, 0, 0, MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 1,
                radius_m, 0.0, 0.0, 0.0,
                degE7_from_deg(centre.lat_deg), degE7_from_deg(centre.lon_deg), 0.0,
                MAV_MISSION_TYPE_FENCE,
            )  # fmt: skip
            sent = n

            def answered(sent: int = sent) -> bool:
                return len(self.mission_replies) > sent

            self.run_until(answered, 2.0)

    def said(self, fragment: str, since: int = 0) -> list[tuple[float, str]]:
        return [(t, text) for t, text in self.texts[since:] if fragment in text]

    def prepare(self, drone_height_m: float) -> None:
        """Rover armed in GUIDED, drone armed, airborne at `drone_height_m` in GUIDED."""
        wall_end = self._wall.now_s() + WALL_LIMIT_S
        while not (
            self.companion_seen
            and self.reference is not None
            and self.rover.heartbeat is not None
            and self.drone.heartbeat is not None
            and self.drone.position is not None
        ):
            if self._wall.now_s() > wall_end:
                raise SessionError("the bridge, the companion or the drone is silent")
            self.pump()
            time.sleep(0.002)
        rover_hb = self.rover.heartbeat
        assert rover_hb is not None
        for _ in range(40):
            if self.rover.heartbeat is not None and self.rover.heartbeat.armed:
                break
            self.rover.set_mode(rover_hb.flavour, 15)  # GUIDED
            self.rover.command(400, 1.0)
            self.wait(0.5)
        if self.rover.heartbeat is None or not self.rover.heartbeat.armed:
            raise SessionError("the rover did not arm")
        drone_hb = self.drone.heartbeat
        assert drone_hb is not None
        ref = self.reference
        assert ref is not None
        if drone_hb.flavour is Flavour.PX4:
            # PX4: arm in AUTO.LOITER, NAV_TAKEOFF to an AMSL altitude (AUTO.TAKEOFF).
            self.drone.command(400, 1.0)
            self.wait(0.3)
            self.drone.command(22, 0, 0, 0, 0, 0, 0, ref.alt_m + drone_height_m)
        else:
            self.drone.set_mode(drone_hb.flavour, 4)  # ArduCopter GUIDED
            self.wait(0.3)
            self.drone.command(400, 1.0)
            self.wait(0.3)
            self.drone.command(22, 0, 0, 0, 0, 0, 0, drone_height_m)

        def airborne() -> bool:
            fix = self.drone.fix(ref)
            return fix is not None and abs(fix.height_m - drone_height_m) < 0.3

        self.run_until(airborne, 30.0)
        if not airborne():
            raise SessionError("the drone did not take off")

    def separation_m(self) -> float:
        ref = self.reference
        assert ref is not None
        r, d = self.rover.fix(ref), self.drone.fix(ref)
        if r is None or d is None:
            return math.nan
        return math.dist(r.ne, d.ne)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def met_figures(text: str) -> tuple[float, float]:
    """(time, separation) of the companion's `coop: met in T s, S m apart`."""
    m = MET.search(text)
    if m is None:
        raise SessionError(f"not a meeting text: {text!r}")
    return float(m.group(1)), float(m.group(2))


@contextmanager
def coop_sitl(tmp_path: Path, drone_autopilot: str = "ardupilot") -> Iterator[CoopSitl]:
    gcs, companion, drone, drone_companion, drone_gcs = (free_udp_port() for _ in range(5))
    ports = tmp_path / "ports.json"
    env = {**os.environ, "ANACLETO_PARAMS": str(REPO / "params")}
    procs: list[subprocess.Popen[bytes]] = []
    with (tmp_path / "bridge.log").open("wb") as out:
        procs.append(
            subprocess.Popen(
                [
                    sys.executable, "-m", "sitl_bridge.cli",
                    "--physics", "planar", "--clock", "lockstep",
                    "--gcs", f"udpout:127.0.0.1:{gcs}",
                    "--companion", f"udpout:127.0.0.1:{companion}",
                    "--drone", drone_autopilot, "--drone-url", f"udpout:127.0.0.1:{drone}",
                    "--ports-file", str(ports), "--home", ",".join(map(str, HOME)),
                    "--seed", "5",
                ],
                cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
            )
        )  # fmt: skip
    relay = Relay(
        f"udpin:127.0.0.1:{drone}",
        f"udpout:127.0.0.1:{drone_companion}",
        f"udpout:127.0.0.1:{drone_gcs}",
    )
    links: list[VehicleLink] = []
    try:
        for _ in range(200):
            if ports.exists() and ports.stat().st_size:
                break
            time.sleep(0.05)
        with (tmp_path / "companion.log").open("wb") as out:
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable, "-m", "companion.cli",
                        "--autopilot", f"udpin:127.0.0.1:{companion}", "--lockstep",
                        "--drone-url", f"udpin:127.0.0.1:{drone_companion}",
                        "--ports-file", str(ports),
                        "--log-dir", str(tmp_path / "logs"),
                        "--state-dir", str(tmp_path / "state"),
                        "--state-source", "autopilot",
                    ],
                    cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
                )
            )  # fmt: skip
        clock = SimTimeClock()
        params = load_named("tuning/coop.yaml", CoopParams, REPO / "params")
        ids = (GCS_SYSID, GCS_COMPONENT, clock, MAV_TYPE_GCS)
        links.append(VehicleLink("rover", f"udpin:127.0.0.1:{gcs}", 1, *ids))
        links.append(VehicleLink("drone", f"udpin:127.0.0.1:{drone_gcs}", 2, *ids))
        yield CoopSitl(links[0], links[1], clock, relay, params, tmp_path / "logs" / "run-001")
    finally:
        for link in links:
            link.close()
        for p in reversed(procs):
            interrupt(p)
        relay.close()
        text = (
            (tmp_path / "companion.log").read_text()
            if (tmp_path / "companion.log").exists()
            else ""
        )
        if "Traceback" in text:
            raise SessionError(f"the companion failed:\n{text}")
        bridge_text = (tmp_path / "bridge.log").read_text()
        if "Traceback" in bridge_text:
            raise SessionError(f"the bridge failed:\n{bridge_text}")
