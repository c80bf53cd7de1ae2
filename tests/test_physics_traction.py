"""The tyre force a wheel gives at a slip grows with its load, as the Coulomb law's μ N does.

The plant caps the shear's slope against the slip at the explicit bound of the leg's side
(`sitl_bridge.physics.contact.shear_slope_cap`); a cap of one value for every wheel made the
shear viscous and the same for a heavy and a light wheel at the small slips of rolling, so
that no split of the torque by load could lower the slip. Here: at equal drive the lightly
loaded front wheels slip more than the heavy rear ones.
"""

from __future__ import annotations

from statistics import fmean

import pytest

from companion.geometry import Wheel
from companion.params import load_named, load_vehicle
from sitl_bridge.params import SimParams
from sitl_bridge.physics.contact import shear_slope_cap
from sitl_bridge.physics.plant import PyBulletPlant
from sitl_bridge.physics.scenario import hold_legs, run

STILL = {w: 0.0 for w in Wheel}
FRONT = (Wheel.FRONT_LEFT, Wheel.FRONT_RIGHT)
REAR = (Wheel.REAR_LEFT, Wheel.REAR_RIGHT)


def test_shear_cap_is_proportional_to_the_load_up_to_the_reference() -> None:
    assert shear_slope_cap(100.0, 60.0, 120.0) == pytest.approx(50.0)
    assert shear_slope_cap(100.0, 120.0, 120.0) == pytest.approx(100.0)
    assert shear_slope_cap(100.0, 500.0, 120.0) == pytest.approx(100.0)  # the explicit bound
    assert shear_slope_cap(100.0, 0.0, 120.0) == 0.0


@pytest.mark.sim
def test_at_equal_drive_torque_the_lighter_wheels_slip_more() -> None:
    # Torque, not duty: at one duty the motors' speed-torque slope keeps the rim speeds alike
    # and the torque follows the load by itself.
    v = load_vehicle()  # CoM ahead of the rear axle: the rear wheels carry more
    drive_nm = 1.0  # above the compaction resistance's 0.7 N m: the rover speeds up gently
    with PyBulletPlant(v, load_named("sim/sim.yaml", SimParams)) as plant:
        run(plant, v, 2.0, lambda _: STILL)
        slip: dict[Wheel, list[float]] = {w: [] for w in Wheel}
        load: dict[Wheel, list[float]] = {w: [] for w in Wheel}
        for k in range(round(4.0 / plant.dt_s)):
            truth = plant.truth()
            legs = hold_legs(v, truth, 24.0, 5.0)
            plant.step(plant.dt_s, {w: drive_nm for w in Wheel}, legs)
            if k * plant.dt_s >= 1.0:
                for w in Wheel:
                    slip[w].append(-plant.truth().wheels[w].slip_longitudinal_mps)
                    load[w].append(plant.truth().wheels[w].normal_load_n)
        speed = plant.truth().vel_ned_mps[0]
    front_load = fmean(fmean(load[w]) for w in FRONT)
    rear_load = fmean(fmean(load[w]) for w in REAR)
    front_slip = fmean(fmean(slip[w]) for w in FRONT)
    rear_slip = fmean(fmean(slip[w]) for w in REAR)
    assert 0.2 < speed < 1.5
    assert rear_load > 1.15 * front_load
    assert front_slip > 0.0 and rear_slip > 0.0
    # Equal shear on less load: a larger share of μ N, a larger slip.
    assert front_slip > 1.1 * rear_slip, (front_slip, rear_slip, front_load, rear_load)
