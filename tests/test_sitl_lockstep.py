"""Lockstep on the companion link, with a small pymavlink companion stand-in that speaks the
documented protocol (sitl_bridge/README.md): it answers LS_TICK k with LS_DONE k."""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil

from sitl_bridge.process import interrupt

REPO = Path(__file__).resolve().parents[1]
R = mavutil.mavlink
pytestmark = pytest.mark.sim


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def bridge(
    *args: str,
) -> Iterator[tuple[mavutil.mavfile, mavutil.mavfile, subprocess.Popen[bytes]]]:
    """A lockstep bridge with a stand-in companion link and a GCS link, both listening here."""
    gcs_port, companion_port = free_udp_port(), free_udp_port()
    companion = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{companion_port}", source_system=1, source_component=191
    )
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    log = tempfile.TemporaryFile()  # noqa: SIM115 - closed below; a full pipe would stall the bridge
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl_bridge.cli",
            "--physics",
            "planar",
            "--clock",
            "lockstep",
            "--gcs",
            f"udpout:127.0.0.1:{gcs_port}",
            "--companion",
            f"udpout:127.0.0.1:{companion_port}",
            *args,
        ],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    try:
        yield companion, gcs, process
    finally:
        interrupt(process)
        companion.close()
        gcs.close()
        log.seek(0)
        err = log.read()
        log.close()
        assert b"Traceback" not in err, err.decode()


def done(companion: mavutil.mavfile, tick: object) -> None:
    companion.mav.named_value_int_send(tick.time_boot_ms, b"LS_DONE", tick.value)  # type: ignore[attr-defined]


def _fields(msg: object) -> tuple[object, ...]:
    d = msg.to_dict()  # type: ignore[attr-defined]
    return tuple(sorted((k, repr(v)) for k, v in d.items()))


def _passthrough_params(target: Path) -> Path:
    """The tree's parameters with the ArduPilot outputs 1 and 3 passing RC input 1 and 3
    through (RCIN1/RCIN3) and SYSID_MYGCS = 1, as the runner sets up the autopilot-outputs
    backend's RC override method."""
    shutil.copytree(REPO / "params", target)
    bridge_yaml = target / "sim" / "bridge.yaml"
    text = bridge_yaml.read_text()
    for key, value in (("left_function", 51), ("right_function", 53), ("gcs_sysid", 1)):
        text, count = re.subn(rf"(?m)^(  {key}:) \d+", rf"\g<1> {value}", text)
        assert count == 1, key
    bridge_yaml.write_text(text)
    return target


def lockstep_run(seed: int, params_dir: Path, ticks: int = 100) -> list[tuple[object, ...]]:
    """Run `ticks` lockstep ticks as the companion; drive the wheels from tick 10 with the
    autopilot-outputs backend (arm, RC override of the RCIN1/RCIN3 outputs). Returns every
    autopilot message, in order."""
    seen: list[tuple[object, ...]] = []
    args = ("--seed", str(seed), "--duration", str(ticks / 50.0), "--params-dir", str(params_dir))
    with bridge(*args) as (companion, _, process):
        last_k = 0
        deadline = time.monotonic() + 60
        while last_k < ticks and time.monotonic() < deadline:
            msg = companion.recv_match(blocking=True, timeout=1.0)
            if msg is None:
                assert process.poll() is None, "bridge stopped early"
                continue
            if msg.get_srcComponent() != 1:
                continue
            seen.append(_fields(msg))
            if msg.get_type() == "NAMED_VALUE_INT" and msg.name == "LS_TICK":
                k = msg.value
                assert msg.time_boot_ms == k * 20  # t_k = k T, T = 1/50 s
                if k == last_k:  # a copy sent while our answer was on its way: answer again
                    seen.pop()
                    done(companion, msg)
                    continue
                assert k == last_k + 1, f"tick {k} after {last_k}"
                last_k = k
                if k == 10:
                    companion.mav.command_long_send(
                        1, 1, R.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0
                    )
                    companion.mav.rc_channels_override_send(
                        1, 1, 1800, 65535, 1700, 65535, 65535, 65535, 65535, 65535
                    )
                done(companion, msg)
            elif hasattr(msg, "time_boot_ms"):
                assert msg.time_boot_ms <= (last_k + 1) * 20  # simulated time, never ahead
        assert last_k == ticks
    return seen


def test_two_lockstep_runs_with_the_same_seed_give_identical_telemetry(tmp_path: Path) -> None:
    params = _passthrough_params(tmp_path / "params")
    first = lockstep_run(seed=11, params_dir=params)
    second = lockstep_run(seed=11, params_dir=params)
    other = lockstep_run(seed=12, params_dir=params)
    assert len(first) > 350  # about 200 messages per simulated second
    assert first == second
    gps = [m for m in first if ("mavpackettype", "'GPS_RAW_INT'") in m]
    assert gps != [m for m in other if ("mavpackettype", "'GPS_RAW_INT'") in m]
    # The rover moved under the passed-through throttles: GLOBAL_POSITION_INT changed.
    positions = [dict(m) for m in first if ("mavpackettype", "'GLOBAL_POSITION_INT'") in m]
    assert (
        positions[0]["lat"] != positions[-1]["lat"] or positions[0]["lon"] != positions[-1]["lon"]
    )
    acks = [dict(m) for m in first if ("mavpackettype", "'COMMAND_ACK'") in m]
    assert [a["result"] for a in acks] == ["0"]  # the arming; RC override has no answer


def test_while_lockstep_waits_ls_tick_is_repeated_gcs_heartbeats_go_on_then_real_time() -> None:
    # The wait on tick 5 (2.2 s) stays well inside the lockstep timeout (4 s), so a loaded
    # machine cannot make the bridge give up on the companion while the test still watches.
    with bridge("--lockstep-timeout", "4.0", "--lockstep-retry", "0.1") as (companion, gcs, _):
        # Answer ticks 1-4, then sit on tick 5 for 2.2 s of wall time.
        held = None
        while held is None:
            msg = companion.recv_match(type="NAMED_VALUE_INT", blocking=True, timeout=5)
            assert msg is not None
            if msg.value < 5:
                done(companion, msg)
            else:
                held = msg
        assert held.value == 5
        while gcs.recv_match(blocking=False) is not None:
            pass  # what the GCS heard before the wait
        companion_kinds, ticks = [], []
        deadline = time.monotonic() + 2.2
        while time.monotonic() < deadline:
            msg = companion.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
            companion_kinds.append(msg.get_type())
            if msg.get_type() == "NAMED_VALUE_INT":
                ticks.append(msg.value)
        # Simulated time stood still: the companion heard nothing but copies of LS_TICK 5,
        # every retry interval (0.1 s; fewer on a loaded host), and no wall-time HEARTBEAT.
        assert set(companion_kinds) == {"NAMED_VALUE_INT"} and set(ticks) == {5}, companion_kinds
        assert 5 <= len(ticks) <= 23, len(ticks)
        gcs_kinds, gcs_names = [], set()
        while (m := gcs.recv_match(blocking=False)) is not None:
            gcs_kinds.append(m.get_type())
            if m.get_type() == "NAMED_VALUE_INT":
                gcs_names.add(m.name)
        assert gcs_kinds.count("HEARTBEAT") >= 2  # the ground stations keep their link
        assert not gcs_names & {"LS_TICK", "LS_DONE"}  # lockstep never reaches the GCS
        done(companion, held)
        # Answer up to tick 20, then stop: after the 4 s timeout the bridge runs on by itself.
        last = 5
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and last < 40:
            msg = companion.recv_match(type="NAMED_VALUE_INT", blocking=True, timeout=0.5)
            if msg is None or msg.value == last:  # a copy of the tick just answered
                continue
            assert msg.value > last
            last = msg.value
            if last <= 20:
                done(companion, msg)
        assert last >= 40, f"the bridge stopped at tick {last} without a companion"
