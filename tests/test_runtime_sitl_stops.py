"""Stopping the rover against the SITL bridge (planar plant, lockstep): a companion killed
mid-mission (the RoboClaws' serial timeout stops the motors) and a disarm mid-mission (every
wheel zero on the tick it is seen). Harness: `test_runtime_sitl_support.py`.
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any

import numpy as np
import pytest
from test_runtime_sitl_support import Sitl, arm_and_start, run, sitl, until, waypoints

from sitl_bridge.process import interrupt

pytestmark = pytest.mark.sim
__all__ = ["sitl"]  # the fixture: bridge, companion and router for one flavour


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_killed_companion_motors_stop_within_the_serial_timeout(sitl: Sitl) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    items = waypoints(sitl.flavour, [(30.0, 0.0)])

    def speed_mps(m: Any) -> float:
        return math.hypot(m.vx, m.vy) / 100.0

    async def body(system: Any) -> tuple[float, float | None]:
        await MissionRawAsync(system).upload_mission(items)
        await arm_and_start(system)
        moving = await until(
            sitl,
            lambda: any(speed_mps(m) > 0.3 for m in sitl.router.of("GLOBAL_POSITION_INT")[-5:]),
            60.0,
        )
        assert moving, "the rover never got going"
        sitl.companion.kill()  # SIGKILL: no goodbye, no zero command
        sitl.companion.wait()
        killed_s = sitl.router.of("GLOBAL_POSITION_INT")[-1].time_boot_ms / 1000.0
        stopped: list[float] = []

        def at_rest() -> bool:
            for m in sitl.router.of("GLOBAL_POSITION_INT"):
                t = m.time_boot_ms / 1000.0
                if t > killed_s and speed_mps(m) < 0.05:
                    stopped.append(t)
                    return True
            return False

        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not at_rest():
            await asyncio.sleep(0.2)
        return killed_s, (stopped[0] if stopped else None)

    killed_s, stopped_s = run(sitl, body)
    assert stopped_s is not None, "the rover kept rolling"
    # RoboClaw serial timeout 0.5 s (runtime.yaml), then the rover coasts to rest on its own
    # rolling resistance: well under a second more.
    print(f"rover at rest {stopped_s - killed_s:.2f} s (simulated) after the companion was killed")
    assert stopped_s - killed_s < 0.5 + 0.5, (killed_s, stopped_s)


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_disarm_mid_mission_zeroes_every_wheel_on_the_tick_it_is_seen(sitl: Sitl) -> None:
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    items = waypoints(sitl.flavour, [(30.0, 0.0)])

    async def body(system: Any) -> bool:
        await MissionRawAsync(system).upload_mission(items)
        await arm_and_start(system)
        moving = await until(
            sitl,
            lambda: any(
                math.hypot(m.vx, m.vy) > 30 for m in sitl.router.of("GLOBAL_POSITION_INT")[-5:]
            ),
            60.0,
        )
        await ActionAsync(system).disarm()
        await asyncio.sleep(1.0)
        return moving

    assert run(sitl, body)
    interrupt(sitl.companion)  # flush and close the run log
    rows = np.genfromtxt(
        sitl.run_dir / "run.csv", delimiter=",", names=True, dtype=None, encoding="utf-8"
    )
    wheels = [f"duty_wheel_{n}" for n in (1, 2, 3, 4)]
    driving = [i for i, r in enumerate(rows) if r["activity"] == "mission"]
    assert driving, "never drove"
    last = driving[-1]
    assert max(abs(rows[w][last]) for w in wheels) > 0.05  # it was driving on its last tick
    first_idle = last + 1
    assert rows["activity"][first_idle] == "idle"
    assert all(rows[w][first_idle] == 0.0 for w in wheels)  # the very next tick: all zero
    assert all(rows[w][first_idle:].max() == 0.0 for w in wheels)
