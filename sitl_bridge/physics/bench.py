"""How many times faster than real time the PyBullet plant runs alone (benchmark, not a test).

The rover is dropped on flat ground and driven straight with constant duties through the DC
motor model at every physics step, legs held by a hip loop, as the bridge would drive it;
`truth()` is read every step (the motor model needs the spin rates). Wall-clock time is
measured with `time.perf_counter`, which only benchmarks may read.
"""

from __future__ import annotations

import time

from companion.geometry import Wheel
from companion.params import defaults, load_named, load_vehicle
from sitl_bridge.params import SimParams
from sitl_bridge.physics.plant import PyBulletPlant
from sitl_bridge.physics.scenario import run

__all__ = ["physics_realtime_factor"]

_DRIVE_DUTY = 0.6  # about 0.5 m/s on flat sand
_BATTERY_V = 24.0


def physics_realtime_factor(seconds: float, sim: SimParams | None = None) -> float:
    """Simulated seconds per wall-clock second over `seconds` of simulated driving."""
    vehicle = load_vehicle()
    if sim is None:
        try:
            sim = load_named("sim/sim.yaml", SimParams)
        except FileNotFoundError:
            sim = defaults(SimParams)
    with PyBulletPlant(vehicle, sim) as plant:
        steps = max(1, round(seconds / plant.dt_s))
        duty = {w: _DRIVE_DUTY for w in Wheel}
        start = time.perf_counter()
        run(plant, vehicle, steps * plant.dt_s, lambda _: duty, battery_v=_BATTERY_V)
        elapsed = time.perf_counter() - start
        return steps * plant.dt_s / elapsed
