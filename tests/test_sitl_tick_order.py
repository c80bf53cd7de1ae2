"""What the ground station hears of a lockstep tick, in order (sitl_bridge/bridge.py, `run`).

The bridge sends the companion its datagram of tick k first; what the GCS is sent while the
companion computes (the companion's own messages forwarded, replies) goes out with the GCS
datagram of tick k+1, after the companion has LS_TICK k+1. The GCS must still hear it all in
order: tick k's telemetry, then what the companion said in tick k, then tick k+1's telemetry.

A real bridge process (planar plant, lockstep), a companion of this file's own over pymavlink
that answers each LS_TICK k with NAMED_VALUE_FLOAT "TICK" = k and then LS_DONE k, and a raw UDP
socket as the ground station, its datagrams split into frames by the test's own framer.
"""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm
from test_sitl_datagrams import split_frames
from test_sitl_support import free_udp_port, start_lockstep_bridge, stop_bridge

TICKS = 80


def _name(msg: apm.MAVLink_message) -> str:
    name = msg.name if isinstance(msg.name, str) else msg.name.decode()
    return str(name.rstrip("\x00"))


@pytest.mark.sim
@pytest.mark.timeout(60)
def test_the_gcs_hears_tick_k_then_the_companion_of_tick_k_then_tick_k_plus_1(
    tmp_path: Path,
) -> None:
    gcs_port, companion_port = free_udp_port(), free_udp_port()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", gcs_port))
    gcs.setblocking(False)
    companion = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{companion_port}", source_system=1, source_component=191
    )
    log = tmp_path / "bridge.log"
    bridge = start_lockstep_bridge(log, gcs_port, companion_port)
    received: list[bytes] = []
    try:
        answered = 0
        deadline = time.monotonic() + 40
        while answered < TICKS and time.monotonic() < deadline:
            msg = companion.recv_match(type="NAMED_VALUE_INT", blocking=True, timeout=0.1)
            if msg is not None and _name(msg) == "LS_TICK" and int(msg.value) > answered:
                k = int(msg.value)
                companion.mav.named_value_float_send(msg.time_boot_ms, b"TICK", float(k))
                companion.mav.named_value_int_send(msg.time_boot_ms, b"LS_DONE", k)
                answered = k
            while True:
                try:
                    received.append(gcs.recv(65536))
                except BlockingIOError:
                    break
        assert answered >= TICKS, f"lockstep reached tick {answered} only"
    finally:
        stop_bridge(bridge, log)
        companion.close()
        gcs.close()

    parser = apm.MAVLink(None)
    # In GCS order: ("imu", k) for tick k's HIGHRES_IMU (sampled at t_k = k T), ("said", k) for
    # the companion's "TICK" k forwarded; with the index of the datagram that carried each.
    events: list[tuple[str, int, int]] = []
    for i, datagram in enumerate(received):
        for frame in split_frames(datagram):
            msg = parser.parse_char(frame.raw)
            if msg is None:
                continue
            if msg.get_type() == "HIGHRES_IMU" and frame.compid == 1:
                events.append(("imu", round(msg.time_usec / 20_000), i))
            elif msg.get_type() == "NAMED_VALUE_FLOAT" and _name(msg) == "TICK":
                assert frame.compid == 191  # forwarded with its own bytes
                events.append(("said", round(msg.value), i))
    said = [(n, k) for n, (kind, k, _) in enumerate(events) if kind == "said"]
    assert [k for _, k in said] == list(range(1, len(said) + 1))  # each once, in order
    assert len(said) >= TICKS - 5
    for n, k in said:
        before = [t for kind, t, _ in events[:n] if kind == "imu"]
        after = [t for kind, t, _ in events[n + 1 :] if kind == "imu"]
        assert before[-1] == k, f"TICK {k} came after tick {before[-1]}'s telemetry"
        if after:
            assert after[0] == k + 1, f"TICK {k} came before tick {after[0]}'s telemetry"
    # The mechanism itself: at least once, "TICK" k rode in the GCS datagram of tick k+1 (the
    # wait's forwards and the next tick's telemetry, one datagram).
    shared = [k for kind, k, i in events if kind == "said" and ("imu", k + 1, i) in events]
    assert shared, "the companion's messages never went with the next tick's telemetry"
