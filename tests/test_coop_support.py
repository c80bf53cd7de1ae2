"""SITL harness of the cooperation tests: the bridge with a drone, the companion with its drone
link, a ground station in the test process. The harness is the rendezvous benchmark's
(tools/bench_rendezvous.py), so the tests and `tools/bench.py` measure the same scenario.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from bench_rendezvous import (
    HEIGHT_M,
    START_DISTANCE_M,
    CoopSitl,
    Meeting,
    coop_sitl,
    meet,
    met_figures,
    place_drone,
)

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
