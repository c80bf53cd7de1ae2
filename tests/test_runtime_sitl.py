"""Acceptance against the SITL bridge (planar plant, lockstep): the companion process drives a
mission that MAVSDK uploads, for both autopilot flavours, and a GUIDED goto with RTL.

Three real processes: the bridge, the companion (`python -m companion.cli --lockstep`), and the
test as ground station (harness: `test_runtime_sitl_support.py`). Stopping the rover (a killed
companion, a disarm) is in `test_runtime_sitl_stops.py`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from test_runtime_sitl_support import (
    HOME,
    M_PER_DEG_LAT,
    M_PER_DEG_LON,
    Sitl,
    arm,
    arm_and_start,
    run,
    sitl,
    until,
    waypoints,
)

pytestmark = pytest.mark.sim
__all__ = ["sitl"]  # the fixture: bridge, companion and router for one flavour
MISSION_STATE_COMPLETE = 5  # MISSION_CURRENT.mission_state


@pytest.mark.parametrize("sitl", ["ardupilot", "px4", "ardupilot/ekf"], indirect=True)
def test_mission_uploaded_by_mavsdk_is_driven_to_completion(sitl: Sitl) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    points = [(3.0, 0.0), (3.0, 3.0)]
    items = waypoints(sitl.flavour, points)
    wanted = [i.seq for i in items if i.seq or sitl.flavour == "px4"]

    async def body(system: Any) -> bool:
        await MissionRawAsync(system).upload_mission(items)
        await arm_and_start(system)
        # The end as a GCS sees it: every item reached, and the autopilot's MISSION_CURRENT
        # stream saying MISSION_STATE_COMPLETE.
        return await until(sitl, lambda: sitl.router.reached() == wanted and complete(), 120.0)

    def complete() -> bool:
        states = [m.mission_state for m in sitl.router.of("MISSION_CURRENT", 1)]
        return MISSION_STATE_COMPLETE in states

    done = run(sitl, body)
    reached = sitl.router.reached()
    kinds = sorted(
        {
            (m.get_srcComponent(), m.get_type())
            for m in sitl.router.seen
            if m.get_srcComponent() != 1
        }
    )
    assert done and reached == wanted, (reached, kinds)
    # The GCS saw the autopilot's current item advance through the mission.
    currents = [m.seq for m in sitl.router.of("MISSION_CURRENT", 1)]
    for seq in wanted:
        assert seq in currents
    texts = [m.text for m in sitl.router.of("STATUSTEXT", 191)]
    assert "Mission complete" in texts
    assert (sitl.run_dir / "link.tlog").exists()
    rows = np.genfromtxt(
        sitl.run_dir / "run.csv", delimiter=",", names=True, dtype=None, encoding="utf-8"
    )
    # The drives' battery voltage, read from the emulated RoboClaws (command 24) once a second.
    assert 18.0 < rows["drive_battery_v"][-1] < 26.0
    assert rows["command_faults"][-1] == 0


def test_reupload_mid_run_switches_to_the_new_mission(sitl: Sitl) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    first = waypoints(sitl.flavour, [(2.0, 0.0), (12.0, 0.0)])
    second = waypoints(sitl.flavour, [(2.0, -2.0)])

    async def body(system: Any) -> bool:
        mission = MissionRawAsync(system)
        await mission.upload_mission(first)
        await arm_and_start(system)
        first_wp = first[-2].seq
        got_first = await until(
            sitl,
            lambda: first_wp in sitl.router.reached(),
            120.0,
        )
        assert got_first, "first waypoint never reached"
        await mission.upload_mission(second)
        return await until(
            sitl,
            lambda: any("Mission complete" in m.text for m in sitl.router.of("STATUSTEXT", 191)),
            120.0,
        )

    assert run(sitl, body), sitl.companion_log.read_text()[-3000:]
    texts = [m.text for m in sitl.router.of("STATUSTEXT", 191)]
    assert any(t.startswith("mission changed") for t in texts), texts


# ArduPilot only: the bridge's PX4 answers a reposition in AUTO.LOITER without streaming the
# new POSITION_TARGET_GLOBAL_INT, which the companion reads its target from.
@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_goto_location_then_return_to_launch(sitl: Sitl) -> None:
    """GUIDED to a point (MAVSDK goto_location = DO_REPOSITION), then RTL home."""
    from mavsdk.asyncio.plugins.action import ActionAsync

    target_n, target_e = 2.0, -2.0
    lat = HOME[0] + target_n / M_PER_DEG_LAT
    lon = HOME[1] + target_e / M_PER_DEG_LON

    def position() -> tuple[float, float]:
        m = sitl.router.of("GLOBAL_POSITION_INT")[-1]
        return (
            (m.lat / 1e7 - HOME[0]) * M_PER_DEG_LAT,
            (m.lon / 1e7 - HOME[1]) * M_PER_DEG_LON,
        )

    def near(n: float, e: float) -> bool:
        p = position()
        return math.hypot(p[0] - n, p[1] - e) < 0.6

    async def body(system: Any) -> tuple[bool, bool]:
        action = ActionAsync(system)
        await arm(system)
        await action.goto_location(lat, lon, HOME[2], math.nan)
        there = await until(sitl, lambda: near(target_n, target_e), 90.0)
        await action.return_to_launch()
        home = await until(sitl, lambda: near(0.0, 0.0), 90.0)
        return there, home

    there, home = run(sitl, body)
    assert there, position()
    assert home, position()
