"""The bridge before the companion's first LS_DONE (`--lockstep-start`), and `--terrain-file`.

A pymavlink stand-in for the companion speaks the lockstep protocol (sitl_bridge/README.md).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
import pytest
from pymavlink import mavutil

from companion.params.schema import ParamError
from sitl_bridge.bridge import Bridge, BridgeConfig, ClockMode
from sitl_bridge.plant_factory import PlantChoiceError
from sitl_bridge.process import interrupt

REPO = Path(__file__).resolve().parents[1]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def bridge(*args: str) -> Iterator[mavutil.mavfile]:
    """A lockstep bridge whose companion link listens here."""
    port = free_udp_port()
    companion = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=1, source_component=191
    )
    log = tempfile.TemporaryFile()  # noqa: SIM115 - closed below; a full pipe would stall the bridge
    cmd = [sys.executable, "-m", "sitl_bridge.cli", "--physics", "planar", "--clock", "lockstep"]
    cmd += ["--gcs", f"udpout:127.0.0.1:{free_udp_port()}", "--companion"]
    cmd += [f"udpout:127.0.0.1:{port}", "--lockstep-timeout", "0.4", *args]
    process = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=log)
    try:
        yield companion
    finally:
        interrupt(process)
        companion.close()
        log.seek(0)
        err = log.read()
        log.close()
        assert b"Traceback" not in err, err.decode()


def listen(
    companion: mavutil.mavfile, seconds: float, until_tick: int | None = None
) -> tuple[list[int], int, int]:
    """LS_TICK values, HEARTBEATs and the latest autopilot time_boot_ms heard in `seconds` (or
    until LS_TICK `until_tick`)."""
    ticks: list[int] = []
    heartbeats, latest_ms = 0, 0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not (until_tick and ticks and ticks[-1] >= until_tick):
        msg = companion.recv_match(blocking=True, timeout=0.1)
        if msg is None or msg.get_srcComponent() != 1:
            continue
        if msg.get_type() == "NAMED_VALUE_INT" and msg.name == "LS_TICK":
            ticks.append(msg.value)
        elif msg.get_type() == "HEARTBEAT":
            heartbeats += 1
        if hasattr(msg, "time_boot_ms"):
            latest_ms = max(latest_ms, msg.time_boot_ms)
    return ticks, heartbeats, latest_ms


@pytest.mark.sim
def test_hold_keeps_simulated_time_at_the_first_tick_until_the_companion_answers() -> None:
    with bridge() as companion:
        # No answer for 2.5 s of wall time, six lockstep timeouts: time stands at t_1.
        ticks, heartbeats, latest_ms = listen(companion, 2.5)
        assert ticks and set(ticks) == {1}, ticks
        assert len(ticks) >= 3  # repeated for a companion that starts listening late
        assert heartbeats >= 2  # the GCS keeps its link meanwhile
        assert latest_ms <= 20
        companion.mav.named_value_int_send(20, b"LS_DONE", 1)
        stepped = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and len(stepped) < 20:
            msg = companion.recv_match(type="NAMED_VALUE_INT", blocking=True, timeout=0.5)
            if msg is not None and msg.name == "LS_TICK" and msg.value > 1:
                if stepped and msg.value == stepped[-1]:
                    continue  # a copy of the tick just answered (lockstep retransmission)
                stepped.append(msg.value)
                companion.mav.named_value_int_send(msg.time_boot_ms, b"LS_DONE", msg.value)
        assert stepped == list(range(2, 22))  # then in lockstep, one tick per answer
        # Silent once lockstep has started: tick 21 repeated until the timeout, then real-time
        # pace, as before.
        ticks, _, _ = listen(companion, 20.0, until_tick=60)
        assert ticks and min(ticks) >= 21 and max(ticks) >= 60, ticks
        assert ticks == sorted(ticks)


@pytest.mark.sim
def test_run_steps_at_real_time_pace_before_any_answer() -> None:
    with bridge("--lockstep-start", "run") as companion:
        # No answer at all, yet simulated time runs (at real-time pace).
        ticks, _, latest_ms = listen(companion, 20.0, until_tick=50)
        assert ticks and max(ticks) >= 50, ticks
        assert latest_ms >= 980


def _heightfield(tmp_path: Path) -> tuple[Path, np.ndarray]:
    # 4 m x 4 m at the default 0.1 m cell: a 5 cm step up to the east of home.
    grid = np.zeros((41, 41))
    grid[:, 25:] = 0.05
    path = tmp_path / "step.csv"
    np.savetxt(path, grid, delimiter=",")
    return path, grid


def test_terrain_file_is_the_pybullet_ground(tmp_path: Path) -> None:
    path, _ = _heightfield(tmp_path)
    b = Bridge(BridgeConfig(physics="pybullet", clock=ClockMode.FAST, terrain_file=path))
    try:
        terrain = b.plant.terrain  # type: ignore[attr-defined]
        assert terrain.kind == "grid"
        assert terrain.height_m(0.0, 0.0) == pytest.approx(0.0)
        assert terrain.height_m(0.0, 1.0) == pytest.approx(0.05)
        assert terrain.half_extent_m() == pytest.approx(2.0)
    finally:
        b.close()


def test_terrain_file_refused_by_the_planar_plant_and_when_unreadable(tmp_path: Path) -> None:
    path, _ = _heightfield(tmp_path)
    with pytest.raises(PlantChoiceError, match="planar"):
        Bridge(BridgeConfig(physics="planar", clock=ClockMode.FAST, terrain_file=path))
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n0,nan\n")
    with pytest.raises(ParamError, match="row 1, column 1 is not finite"):
        Bridge(BridgeConfig(physics="pybullet", clock=ClockMode.FAST, terrain_file=bad))
    result = subprocess.run(
        [sys.executable, "-m", "sitl_bridge.cli", "--physics", "pybullet", "--terrain-file",
         str(tmp_path / "missing.npy"), "--gcs", f"udpout:127.0.0.1:{free_udp_port()}",
         "--companion", f"udpout:127.0.0.1:{free_udp_port()}"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2
    assert "missing.npy" in result.stderr and "Traceback" not in result.stderr
