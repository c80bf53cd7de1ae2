"""SITL harness of the cooperation tests: the bridge with a drone, the companion with its drone
link, a ground station in the test process (sitl_bridge/drone/session.py), and the meeting
scenario of the rendezvous benchmark (tools/bench_rendezvous.py), so the tests and
`tools/bench.py` measure the same thing.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from bench_rendezvous import HEIGHT_M, START_DISTANCE_M, Meeting, meet, place_drone

from sitl_bridge.drone.session import CoopSitl, coop_sitl, met_figures

__all__ = [
    "HEIGHT_M",
    "START_DISTANCE_M",
    "CoopSitl",
    "Meeting",
    "coop_sitl",
    "meet",
    "met_figures",
    "place_drone",
]
