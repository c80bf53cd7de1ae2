#!/usr/bin/env python3
"""The SITL bridge's CPU per lockstep tick, piece by piece (issue 9's real-time factor).

CPU time (`time.process_time`) of the bridge's own process, not wall time: the figures hold on
a loaded host, where wall-clock ratios do not.

- `tick`: the bridge (PyBullet plant, lockstep clock) with its links on free loopback ports and
  nobody listening, ticked `--ticks` times after a warm-up; `Bridge.tick` split into the physics
  (`Actuation.step`, the plant's substeps), the companion's telemetry (build, pack, send), the
  ground station's (built and sent after the companion's datagram has left) and the rest; the
  part of the tick before LS_TICK leaves (`to_ls_tick_cpu_ms`: what the companion waits for);
  UDP datagrams sent per tick on the companion link.
- `serial`: the RoboClaw emulation on its ptys, a child process playing the companion's serial
  traffic (encoder and speed reads, duty writes, one reply awaited each, as the driver does);
  the bridge side's CPU per packet served (read, framing, CRC, reply, write).

    .venv/bin/python tools/bench_sitl_tick.py [--ticks N] [--packets N] [--repeat N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.drivers.packet_serial import Cmd, crc16
from sitl_bridge.bridge import Bridge, BridgeConfig, ClockMode

__all__ = ["serial_cpu", "tick_cpu"]

WARMUP_TICKS = 50


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _CpuMeter:
    """Wraps a callable and adds up the CPU time spent inside it."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn
        self.cpu_s = 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.cpu_s += time.process_time() - t0


def _lockstep_bridge(physics: str) -> Bridge:
    """A lockstep bridge on free loopback ports, with no companion answering."""
    config = BridgeConfig(
        physics=physics,
        clock=ClockMode.LOCKSTEP,
        gcs_url=f"udpout:127.0.0.1:{_free_udp_port()}",
        companion_url=f"udpout:127.0.0.1:{_free_udp_port()}",
    )
    return Bridge(config)


def tick_cpu(ticks: int) -> dict[str, float]:
    bridge = _lockstep_bridge("pybullet")
    try:
        for _ in range(WARMUP_TICKS):
            bridge.tick()
        physics = _CpuMeter(bridge.actuation.step)
        bridge.actuation.step = physics  # type: ignore[method-assign]
        send_telemetry = bridge._send_telemetry
        link_cpu = {bridge.companion.name: 0.0, bridge.gcs.name: 0.0}

        def telemetry(link: Any, built: Any) -> Any:
            t0 = time.process_time()
            try:
                return send_telemetry(link, built)
            finally:
                link_cpu[link.name] += time.process_time() - t0

        bridge._send_telemetry = telemetry  # type: ignore[method-assign]
        sent = bridge.lockstep.sent
        to_ls_tick = {"start": 0.0, "cpu": 0.0}

        def lockstep_sent(k: int, wall_s: float) -> None:
            to_ls_tick["cpu"] += time.process_time() - to_ls_tick["start"]
            sent(k, wall_s)

        bridge.lockstep.sent = lockstep_sent  # type: ignore[method-assign]
        link = bridge.companion
        sent0 = getattr(link, "datagrams_sent", 0)
        t0 = time.process_time()
        for _ in range(ticks):
            to_ls_tick["start"] = time.process_time()
            bridge.tick()
            bridge.serve(0.0)
        total = time.process_time() - t0
        datagrams = getattr(link, "datagrams_sent", float("nan")) - sent0
    finally:
        bridge.close()
    per = 1e3 / ticks
    companion, gcs = link_cpu[bridge.companion.name], link_cpu[bridge.gcs.name]
    return {
        "tick_cpu_ms": round(total * per, 3),
        "to_ls_tick_cpu_ms": round(to_ls_tick["cpu"] * per, 3),
        "physics_cpu_ms": round(physics.cpu_s * per, 3),
        "telemetry_cpu_ms": round((companion + gcs) * per, 3),  # tools/bench.py reads it
        "telemetry_companion_cpu_ms": round(companion * per, 3),
        "telemetry_gcs_cpu_ms": round(gcs * per, 3),
        "rest_cpu_ms": round((total - physics.cpu_s - companion - gcs) * per, 3),
        "companion_datagrams_per_tick": round(datagrams / ticks, 2),
    }


def _client(path: str, packets: int) -> None:
    """The companion's side: one packet at a time, its reply read before the next."""
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    duty = struct.pack(">h", 12000)
    frames = [
        (bytes((0x80, Cmd.READ_ENCODER_M1)), 7),
        (bytes((0x80, Cmd.READ_SPEED_M1)), 7),
        (bytes((0x80, Cmd.DUTY_M1)) + duty, 1),
    ]
    for i in range(packets):
        frame, reply_bytes = frames[i % len(frames)]
        if len(frame) > 2:
            frame += struct.pack(">H", crc16(frame))
        os.write(fd, frame)
        got = 0
        while got < reply_bytes:
            select.select([fd], [], [])
            got += len(os.read(fd, 64))
    os.close(fd)


def serial_cpu(packets: int) -> dict[str, float]:
    bridge = _lockstep_bridge("planar")
    bus = bridge.bus
    try:
        port = "wheels_front"
        path = bus.ports()[port]
        pid = os.fork()
        if pid == 0:
            try:
                _client(path, packets)
            finally:
                os._exit(0)
        t0 = time.process_time()
        fds = bus.fds()
        while True:
            readable, _, _ = select.select(fds, [], [], 0.2)
            if readable:
                bus.serve(1.0, set(readable))
            elif os.waitpid(pid, os.WNOHANG)[0] != 0:
                break
        cpu = time.process_time() - t0
        served = sum(bus.unit(port, a).received for a in bridge.wiring.units()[port])
    finally:
        bridge.close()
    return {"serial_cpu_us_per_packet": round(1e6 * cpu / max(served, 1), 2), "packets": served}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--ticks", type=int, default=1000)
    p.add_argument("--packets", type=int, default=6000)
    p.add_argument("--repeat", type=int, default=3, help="runs; each figure is the least seen")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    runs = [{**tick_cpu(args.ticks), **serial_cpu(args.packets)} for _ in range(args.repeat)]
    # The least CPU time of the runs: other processes only ever add to it (caches, SMT).
    out: dict[str, Any] = {key: min(run[key] for run in runs) for key in runs[0]}
    out["load_average"] = [round(v, 2) for v in os.getloadavg()]
    text = json.dumps(out, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
