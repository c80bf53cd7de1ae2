"""The runtime's SITL harness: the bridge (planar plant, lockstep), the companion process and a
pymavlink router between the bridge's GCS endpoint and MAVSDK that records what a GCS sees
(MISSION_ITEM_REACHED, MISSION_CURRENT, STATUSTEXT) without changing it.

No tests here; the `sitl` fixture is imported by the modules that use it
(`test_runtime_sitl.py`, `test_runtime_sitl_stops.py`).
"""

from __future__ import annotations

import asyncio
import math
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil
from test_link_support import free_udp_port

from sitl_bridge.process import interrupt

REPO = Path(__file__).resolve().parents[1]
HOME = (50.8660, 20.6280, 260.0)
M_PER_DEG_LAT = 111_250.0  # at 50.9° N (WGS-84 meridian radius)
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(HOME[0]))


@dataclass
class Router:
    """Forwards MAVLink both ways between the bridge's GCS link and MAVSDK, keeping a record."""

    bridge_side: Any
    client_side: Any
    seen: list[Any] = field(default_factory=list)
    stop: threading.Event = field(default_factory=threading.Event)

    def run(self) -> None:
        while not self.stop.is_set():
            moved = False
            for src, dst, record in (
                (self.bridge_side, self.client_side, True),
                (self.client_side, self.bridge_side, False),
            ):
                msg = src.recv_msg()
                if msg is None or msg.get_type() == "BAD_DATA":
                    continue
                moved = True
                dst.write(msg.get_msgbuf())
                if record:
                    self.seen.append(msg)
            if not moved:
                time.sleep(0.001)

    def reached(self) -> list[int]:
        """Items reported reached, in order, as the GCS sees them: the bridge re-reports the
        companion's MISSION_ITEM_REACHED as the autopilot's own (component 1)."""
        out: list[int] = []
        for m in self.of("MISSION_ITEM_REACHED"):
            if m.seq not in out:
                out.append(m.seq)
        return out

    def of(self, kind: str, comp: int | None = None) -> list[Any]:
        return [
            m
            for m in list(self.seen)
            if m.get_type() == kind and (comp is None or m.get_srcComponent() == comp)
        ]


@dataclass
class Sitl:
    flavour: str
    router: Router
    client_port: int
    companion_log: Path
    run_dir: Path
    companion: subprocess.Popen[bytes]


@pytest.fixture(params=["ardupilot", "px4"])
def sitl(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Sitl]:
    # "ardupilot" or "ardupilot/ekf": flavour, and the companion's state source.
    flavour, _, source = str(request.param).partition("/")
    gcs, companion, client = free_udp_port(), free_udp_port(), free_udp_port()
    ports = tmp_path / "ports.json"
    # The emulated RoboClaws share two cores with the physics and the clients: a reply can wait
    # longer for the CPU than the 20 ms a real unit on USB needs, so SITL allows 0.2 s.
    params = tmp_path / "params"
    shutil.copytree(REPO / "params", params)
    wiring = params / "wiring.yaml"
    wiring.write_text(wiring.read_text().replace("reply_timeout_s: 0.02", "reply_timeout_s: 0.2"))
    env = {**os.environ, "ANACLETO_PARAMS": str(params)}
    with (tmp_path / "bridge.log").open("wb") as out:
        bridge = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "sitl_bridge.cli",
                "--autopilot",
                flavour,
                "--physics",
                "planar",
                "--clock",
                "lockstep",
                "--gcs",
                f"udpout:127.0.0.1:{gcs}",
                "--companion",
                f"udpout:127.0.0.1:{companion}",
                "--ports-file",
                str(ports),
                "--home",
                ",".join(map(str, HOME)),
                "--seed",
                "5",
            ],
            cwd=REPO,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
        )
    procs = [bridge]
    router = Router(
        mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs}"),
        mavutil.mavlink_connection(f"udpout:127.0.0.1:{client}"),
    )
    thread = threading.Thread(target=router.run, daemon=True)
    try:
        for _ in range(100):
            if ports.exists() and ports.stat().st_size:
                break
            time.sleep(0.05)
        log = tmp_path / "companion.log"
        with log.open("wb") as out:
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "companion.cli",
                        "--autopilot",
                        f"udpin:127.0.0.1:{companion}",
                        "--lockstep",
                        "--ports-file",
                        str(ports),
                        "--log-dir",
                        str(tmp_path / "logs"),
                        "--state-dir",
                        str(tmp_path / "state"),
                        "--state-source",
                        source or "autopilot",
                    ],
                    cwd=REPO,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=env,
                )
            )
        thread.start()
        yield Sitl(flavour, router, client, log, tmp_path / "logs" / "run-001", procs[-1])
    finally:
        for p in reversed(procs):
            interrupt(p)
        router.stop.set()
        if thread.is_alive():
            thread.join()
        companion_log = tmp_path / "companion.log"
        text = companion_log.read_text() if companion_log.exists() else ""
        assert "Traceback" not in text, text


def item(seq: int, north_m: float, east_m: float, current: int = 0) -> Any:
    from mavsdk.asyncio.plugins.mission_raw import MissionItem

    lat = HOME[0] + north_m / M_PER_DEG_LAT
    lon = HOME[1] + east_m / M_PER_DEG_LON
    return MissionItem(
        seq, 6, 16, current, 1, 0.0, 0.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), 0.0, 0
    )


def waypoints(flavour: str, points: list[tuple[float, float]]) -> list[Any]:
    # ArduPilot keeps item 0 for home: the first waypoint is item 1 (MAVSDK's Mission plugin
    # does the same for it).
    first = 1 if flavour == "ardupilot" else 0
    items = [item(0, 0.0, 0.0, current=1)] if first else []
    items += [
        item(first + i, n, e, current=int(first == 0 and i == 0)) for i, (n, e) in enumerate(points)
    ]
    return items


def run(s: Sitl, body: Any) -> Any:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    async def main() -> Any:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://0.0.0.0:{s.client_port}")
            system = await mavsdk.first_autopilot(timeout_s=15.0)
            assert system is not None, "MAVSDK found no autopilot"
            return await asyncio.wait_for(body(system), timeout=240.0)

    return asyncio.run(main())


async def arm(system: Any) -> None:
    """Arm, and wait until the telemetry says so (a GUIDED goto needs no more)."""
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    action, telemetry = ActionAsync(system), TelemetryAsync(system)
    await action.arm()
    for _ in range(50):
        if await telemetry.armed():
            break
        await asyncio.sleep(0.1)


async def arm_and_start(system: Any) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    await arm(system)
    await MissionRawAsync(system).start_mission()


async def until(s: Sitl, predicate: Any, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if s.companion.poll() is not None:
            return False  # the companion exited: its log says why
        await asyncio.sleep(0.2)
    return False
