"""The drone's radio in a SITL session: one link shared by the companion and a ground station.

    python -m sitl_bridge.drone.relay BRIDGE_URL COMPANION_URL GCS_URL

Everything from the bridge's drone endpoint goes to both clients, everything from either client
to the bridge, as mavlink-router shares one radio. A line `cut` on standard input drops all
traffic to and from the companion from then on (the link lost for good) and is answered on
standard output with `cut <t>`: the drone's `time_boot_ms` (in seconds) of the last message the
companion was passed.

It runs in a process of its own so that it forwards as soon as a datagram lands. The session's
simulated time runs several times faster than the wall clock and the companion reads the drone
link at each lockstep tick, so a relay that waits its turn for an interpreter lock shared with a
busy ground station delays the drone's messages by whole ticks of simulated time, and on a
loaded host by the companion's drone timeout (half a simulated second is about 80 ms of wall
time at 6x).
"""

from __future__ import annotations

import os
import select
import sys
from typing import Any

from pymavlink import mavutil

from companion.stop_signals import ignore_stop_signals

__all__ = ["forward", "main"]


def forward(src: Any, *destinations: Any) -> float | None:
    """Pass every whole message waiting on `src` to `destinations`; the `time_boot_ms` (s) of
    the last one that carried it, or None."""
    last: float | None = None
    while (msg := src.recv_msg()) is not None:
        if msg.get_type() == "BAD_DATA":
            continue
        for dst in destinations:
            dst.write(msg.get_msgbuf())
        if hasattr(msg, "time_boot_ms"):
            last = msg.time_boot_ms / 1000.0
    return last


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 3:
        sys.stderr.write("usage: " + __doc__.split("\n\n")[1].strip() + "\n")
        return 2
    bridge, companion, gcs = (mavutil.mavlink_connection(url) for url in args)
    control = sys.stdin.fileno()
    cut = False
    last_time_boot_s = 0.0
    try:
        while True:
            fds = [bridge.fd, gcs.fd] + ([] if cut else [companion.fd]) + [control]
            ready, _, _ = select.select(fds, [], [], 0.1)
            if control in ready:
                line = os.read(control, 64)
                if not line:
                    return 0  # the session has gone
                if line.strip() == b"cut":
                    cut = True
                    # The answer is this process's wire to the session, not a log line.
                    sys.stdout.write(f"cut {last_time_boot_s:.3f}\n")
                    sys.stdout.flush()
            to_clients = (gcs,) if cut else (gcs, companion)
            t = forward(bridge, *to_clients)
            if t is not None and not cut:
                last_time_boot_s = t
            forward(gcs, bridge)
            if not cut:
                forward(companion, bridge)
    except KeyboardInterrupt:
        return 0
    finally:
        for link in (bridge, companion, gcs):
            link.close()
        ignore_stop_signals()


if __name__ == "__main__":
    sys.exit(main())
