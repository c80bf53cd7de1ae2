#!/usr/bin/env python3
"""The SITL bridge's CPU per lockstep tick, piece by piece (issue 9's real-time factor).

CPU time (`time.process_time`) of each process, not wall time: the figures hold on
a loaded host, where wall-clock ratios do not.

- `tick`: the bridge (PyBullet plant, lockstep clock) with its links on free loopback ports and
  nobody listening, ticked `--ticks` times after a warm-up; `Bridge.tick` split into the physics
  (`Actuation.step`, the plant's substeps), the companion's telemetry (build, pack, send), the
  ground station's (built and sent after the companion's datagram has left) and the rest; the
  part of the tick before LS_TICK leaves (`to_ls_tick_cpu_ms`: what the companion waits for);
  UDP datagrams sent per tick on the companion link.
- `serial`: a companion tick's RoboClaw traffic, the companion's own driver
  (`RoboClawActuators`: the feedback round with the knee board, the duties, the health once a
  second) in a child process against the bridge's emulated units on their ptys; CPU per tick
  at both ends.

    .venv/bin/python tools/bench_sitl_tick.py [--ticks N] [--repeat N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.clock import MonotonicClock
from sitl_bridge.bridge import Bridge, BridgeConfig, ClockMode

__all__ = ["serial_tick_cpu", "tick_cpu"]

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


def _driver_client(ports: dict[str, str], ticks: int, out_fd: int) -> None:
    """The companion's RoboClaw driver on the bridge's ptys, a tick's traffic at a time: the
    feedback round (hip encoders with the knee board, speeds), the knees, the duties; the
    health once a second of ticks, as the runtime reads it. Its CPU per tick goes to out_fd."""
    from companion.drivers.roboclaw_actuators import RoboClawActuators
    from companion.params import load_runtime, load_vehicle
    from companion.params.wiring import load_wiring

    wiring = load_wiring().with_devices(ports)
    runtime = load_runtime()
    health_every = max(1, round(runtime.loop.control_rate_hz))
    drive = RoboClawActuators.open(
        wiring, load_vehicle(), MonotonicClock(), runtime.failsafe.roboclaw_serial_timeout_s
    )
    duties = dict.fromkeys(wiring.actuators, 0.1)
    try:
        t0 = 0.0
        for k in range(WARMUP_TICKS + ticks):
            if k == WARMUP_TICKS:
                t0 = time.process_time()
            drive.read_feedback()
            drive.read_knees()
            drive.set_duties(duties)
            if k % health_every == 0:
                drive.read_health()
        os.write(out_fd, json.dumps({"cpu_s": time.process_time() - t0}).encode())
    finally:
        drive.close()


def serial_tick_cpu(ticks: int) -> dict[str, float]:
    """CPU per tick of the RoboClaw traffic of a companion tick, at both ends: the bridge
    serving its emulated units (its start-up exchanges included, a few packets in thousands)
    and the companion's driver, in a child process, asking them."""
    bridge = _lockstep_bridge("planar")
    bus = bridge.bus
    read_fd, write_fd = os.pipe()
    try:
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                os.close(read_fd)
                _driver_client(bus.ports(), ticks, write_fd)
                code = 0
            finally:
                os._exit(code)
        os.close(write_fd)
        fds = bus.fds()
        t0 = time.process_time()
        while True:
            readable, _, _ = select.select(fds, [], [], 0.2)
            if readable:
                bus.serve(bridge.t_s, set(readable))
            elif os.waitpid(pid, os.WNOHANG)[0] != 0:
                break
        cpu_s = time.process_time() - t0
        report = json.loads(os.read(read_fd, 4096) or b"{}")
    finally:
        os.close(read_fd)
        bridge.close()
    if "cpu_s" not in report:
        raise RuntimeError("the companion's RoboClaw driver (child process) gave no figure")
    return {
        "serial_bridge_cpu_ms_per_tick": round(1e3 * cpu_s / (WARMUP_TICKS + ticks), 3),
        "serial_companion_cpu_ms_per_tick": round(1e3 * report["cpu_s"] / ticks, 3),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--ticks", type=int, default=1000)
    p.add_argument("--repeat", type=int, default=3, help="runs; each figure is the least seen")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    runs = [{**tick_cpu(args.ticks), **serial_tick_cpu(args.ticks)} for _ in range(args.repeat)]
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
