"""`python -m companion.coop`: start or stop a cooperative behaviour from the command line.

    python -m companion.coop [--url udpin:0.0.0.0:14550] [--sysid 1] [--timeout 3] \\
        rover_follows_drone|drone_follows_rover|meet_midpoint|meet_min_time|off

A ground station's command: it sends the behaviour's COMMAND_LONG to the companion (its
system, component 191), which runs the cooperation (companion/coop/README.md), and prints the
COMMAND_ACK. Exit status 0 when ACCEPTED, 1 for another result, 2 when no answer came.
"""

from __future__ import annotations

import argparse
import os
import sys

from companion.clock import MonotonicClock
from companion.coop.core import Behaviour
from companion.coop.service import MAV_CMD_COOP, CoopCommand

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

__all__ = ["COMMANDS", "main", "parse_args"]

COMPANION_COMPONENT = 191
GCS_SYSID, GCS_COMPONENT = 255, 190  # a ground station's ids (MAV_COMP_ID_MISSIONPLANNER)
RESULTS = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED"}
COMMANDS = {
    Behaviour.OFF: CoopCommand.STOP,
    Behaviour.MEET_MIDPOINT: CoopCommand.MEET_MIDPOINT,
    Behaviour.MEET_MIN_TIME: CoopCommand.MEET_MIN_TIME,
    Behaviour.DRONE_FOLLOWS_ROVER: CoopCommand.DRONE_FOLLOWS_ROVER,
    Behaviour.ROVER_FOLLOWS_DRONE: CoopCommand.ROVER_FOLLOWS_DRONE,
}
RESEND_S = 0.5  # the command again, as a GCS does, until the ACK or the timeout


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m companion.coop", description=__doc__)
    p.add_argument("behaviour", choices=[b.value for b in Behaviour], help="behaviour, or off")
    p.add_argument(
        "--url", default="udpin:0.0.0.0:14550", help="MAVLink link to the rover (a GCS's)"
    )
    p.add_argument("--sysid", type=int, default=1, help="the rover's (the companion's) system id")
    p.add_argument("--timeout", type=float, default=3.0, help="seconds to wait for the ACK")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    code = COMMANDS[Behaviour(args.behaviour)]
    try:
        conn = mavutil.mavlink_connection(
            args.url, source_system=GCS_SYSID, source_component=GCS_COMPONENT
        )
    except (OSError, ValueError) as exc:
        print(f"coop: cannot open {args.url!r}: {exc}", file=sys.stderr)
        return 2
    try:
        clock = MonotonicClock()  # this tool's own time (a person at a terminal)
        end = clock.now_s() + args.timeout
        next_send = 0.0
        while clock.now_s() < end:
            if clock.now_s() >= next_send:
                conn.mav.heartbeat_send(6, 8, 0, 0, 4)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
                conn.mav.command_long_send(
                    args.sysid, COMPANION_COMPONENT, MAV_CMD_COOP, 0, float(code), 0, 0, 0, 0, 0, 0
                )
                next_send = clock.now_s() + RESEND_S
            msg = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
            if msg is None or msg.command != MAV_CMD_COOP:
                continue
            if (msg.get_srcSystem(), msg.get_srcComponent()) != (args.sysid, COMPANION_COMPONENT):
                continue
            name = RESULTS.get(msg.result, str(msg.result))
            print(f"coop: {args.behaviour}: {name}")
            return 0 if msg.result == 0 else 1
        print(f"coop: no answer from {args.sysid}/{COMPANION_COMPONENT}", file=sys.stderr)
        return 2
    finally:
        conn.close()


if __name__ == "__main__":
    sys.exit(main())
