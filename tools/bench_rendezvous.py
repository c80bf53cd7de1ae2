"""The rover–drone rendezvous in SITL, end to end: the figures of issue 10 for tools/bench.py.

    python tools/bench_rendezvous.py [--quick]

On a cooperation SITL session (sitl_bridge/drone/session.py: the bridge with its drone, the
companion with its drone link, a pymavlink ground station): the drone hovering 40 m north of
the rover (20 m with `--quick`), the GCS commands a meeting at the midpoint, then (the drone put
back) one in minimum time. The times are the companion's own (`coop: met in T s, S m apart`,
from the command to the meeting in simulated time), beside the geometric predictions
(companion.coop.geometry). The cooperation SITL tests (tests/test_coop_sitl*.py) use
`place_drone` and `meet` from here.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from companion.coop import geometry as geo  # noqa: E402
from companion.coop.core import DroneTarget  # noqa: E402
from companion.coop.service import MAV_RESULT_ACCEPTED, CoopCommand  # noqa: E402
from sitl_bridge.drone.session import CoopSitl, coop_sitl, met_figures  # noqa: E402

__all__ = ["HEIGHT_M", "START_DISTANCE_M", "Meeting", "meet", "place_drone", "rendezvous"]

START_DISTANCE_M = 40.0  # issue 10's start
QUICK_START_DISTANCE_M = 20.0
HEIGHT_M = 10.0
MEET_TIMEOUT_S = 120.0  # simulated


@dataclass(frozen=True)
class Meeting:
    took_s: float  # the companion's figure: command to meeting, simulated time
    separation_m: float  # when it said so
    predicted_s: float  # the geometry's, from where both were at the command
    settled_separation_m: float  # the GCS's view, 3 s later


def place_drone(sitl: CoopSitl, north_m: float, east_m: float) -> None:
    """Stop any behaviour and hover the drone at (north, east) from the rover."""
    if sitl.coop(CoopCommand.STOP) != MAV_RESULT_ACCEPTED:
        raise RuntimeError("the companion refused to stop")
    ref = sitl.reference
    rover = sitl.rover.fix(ref) if ref else None
    if ref is None or rover is None:
        raise RuntimeError("no rover position")
    spot = (rover.north_m + north_m, rover.east_m + east_m)

    def there() -> bool:
        d = sitl.drone.fix(ref)
        return d is not None and math.dist(d.ne, spot) < 0.1 and d.ground_speed_mps < 0.05

    t_end = sitl.clock.now_s() + 40.0
    while not there() and sitl.clock.now_s() < t_end:
        sitl.drone.send_drone_target(ref, DroneTarget(spot, HEIGHT_M, None))
        sitl.wait(0.2)
    if not there():
        raise RuntimeError(f"drone did not reach {spot}")


def meet(sitl: CoopSitl, code: CoopCommand, distance_m: float = START_DISTANCE_M) -> Meeting:
    """A meeting commanded by the GCS, the drone first put `distance_m` north of the rover."""
    place_drone(sitl, distance_m, 0.0)
    ref = sitl.reference
    assert ref is not None
    rover, drone = sitl.rover.fix(ref), sitl.drone.fix(ref)
    assert rover is not None and drone is not None
    v = sitl.params.vehicles
    plan = geo.midpoint_time_s if code is CoopCommand.MEET_MIDPOINT else geo.min_time_s
    predicted = plan(rover.ne, drone.ne, v.rover_speed_mps, v.drone_speed_mps)
    n = len(sitl.texts)
    if sitl.coop(code) != MAV_RESULT_ACCEPTED:
        raise RuntimeError(f"{code.name} refused; texts {sitl.texts[n:]}")
    sitl.run_until(lambda: bool(sitl.said("met in", n)), MEET_TIMEOUT_S)
    met = sitl.said("met in", n)
    if not met:
        raise RuntimeError(f"{code.name}: never met; texts {sitl.texts[n:]}")
    took_s, separation = met_figures(met[0][1])
    sitl.wait(3.0)  # and both stay met
    return Meeting(took_s, separation, predicted, sitl.separation_m())


def rendezvous(quick: bool) -> dict[str, Any]:
    """The `rendezvous` section of tools/bench.py (module doc)."""
    distance = QUICK_START_DISTANCE_M if quick else START_DISTANCE_M
    with (
        tempfile.TemporaryDirectory(prefix="bench-rendezvous-") as tmp,
        coop_sitl(Path(tmp)) as sitl,
    ):
        sitl.prepare(HEIGHT_M)
        mid = meet(sitl, CoopCommand.MEET_MIDPOINT, distance)
        fast = meet(sitl, CoopCommand.MEET_MIN_TIME, distance)
    return {
        "midpoint_time_s": mid.took_s,
        "min_time_s": fast.took_s,
        "final_separation_m": max(mid.separation_m, fast.separation_m),
        "start_distance_m": distance,
        "midpoint_predicted_s": mid.predicted_s,
        "min_time_predicted_s": fast.predicted_s,
        "midpoint_separation_m": mid.separation_m,
        "min_time_separation_m": fast.separation_m,
        "speedup": mid.took_s / fast.took_s,
        "clock": "simulated seconds (lockstep), the companion's own",
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--quick", action="store_true", help=f"start {QUICK_START_DISTANCE_M:.0f} m apart"
    )
    args = p.parse_args(argv)
    print(json.dumps(rendezvous(args.quick), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
