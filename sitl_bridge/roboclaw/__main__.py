"""Run the RoboClaw and knee-sensor emulation alone, in real time, for bench work on a driver.

    python -m sitl_bridge.roboclaw [--wiring params/wiring.yaml] [--ports-file ports.json]

Prints the pty of every port and writes the ports file the companion's `--ports-file` reads.
No plant is attached: encoders and currents stay at zero unless a client moves them; duty and
the serial timeout behave as on the controller. Stop with Ctrl-C.
"""

from __future__ import annotations

import argparse
import logging
import threading
from pathlib import Path

from companion.clock import MonotonicClock
from companion.params import load_vehicle
from companion.params.wiring import load_wiring
from companion.stop_signals import stop_on_signals
from sitl_bridge.roboclaw.bus import RoboClawBus
from sitl_bridge.roboclaw.serve import ServeThread


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sitl_bridge.roboclaw", description=__doc__)
    parser.add_argument("--wiring", type=Path, default=None, help="wiring file (default: params)")
    parser.add_argument(
        "--ports-file", type=Path, default=Path("roboclaw-ports.json"), help="ports file to write"
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log every packet problem")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO)

    clock = MonotonicClock()
    done = threading.Event()
    bus = RoboClawBus(load_wiring(args.wiring), load_vehicle(), clock)
    with stop_on_signals(done.set), bus:
        bus.write_ports_file(args.ports_file)
        for name, path in bus.ports().items():
            print(f"{name:14s} {path}")
        print(f"ports file: {args.ports_file}")
        with ServeThread(bus, clock.now_s):
            done.wait()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
