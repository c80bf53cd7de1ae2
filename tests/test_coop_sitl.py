"""Acceptance of the cooperative behaviours in SITL (planar rover, simulated ArduCopter, lockstep).

The companion runs the cooperation over its second link, to the drone (tests/test_coop_support.py);
the test is a ground station that starts and stops behaviours by COMMAND_LONG to the companion
and watches both vehicles. One world serves the behaviour tests in turn (each first puts the
drone where it needs it); tests that need a world of their own are in
tests/test_coop_sitl_alone.py. Times are simulated seconds; meeting times are the companion's
own (its `coop: met in T s` STATUSTEXT, from the command to the meeting on its clock).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from test_coop_support import HEIGHT_M, START_DISTANCE_M, CoopSitl, coop_sitl, meet, place_drone

from companion.coop import geometry as geo
from companion.coop.core import DroneTarget
from companion.coop.service import (
    MAV_CMD_COOP,
    MAV_CMD_DO_FOLLOW,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_UNSUPPORTED,
    CoopCommand,
)

pytestmark = pytest.mark.sim

ROVER_HOLD = 4  # ArduPilot Rover HOLD
ROVER_GUIDED = 15


def _rover_mode(sitl: CoopSitl) -> int | None:
    hb = sitl.rover.heartbeat
    return hb.custom_mode if hb is not None else None


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[CoopSitl]:
    with coop_sitl(tmp_path_factory.mktemp("coop")) as sitl:
        sitl.prepare(HEIGHT_M)
        yield sitl


def checked_meet(sitl: CoopSitl, code: CoopCommand) -> tuple[float, float, float]:
    """(meeting time, separation when met, predicted time) of a meeting from 40 m; both then
    stay met, and the behaviour was never stopped."""
    n = len(sitl.texts)
    m = meet(sitl, code)
    assert m.settled_separation_m <= 1.0
    # Nothing stopped the meeting (the stop before it, of the previous behaviour, aside).
    started = max(k for k, (_, text) in enumerate(sitl.texts) if "started" in text)
    assert started >= n and not sitl.said("stopped", started), sitl.texts[n:]
    return m.took_s, m.separation_m, m.predicted_s


def test_meet_at_midpoint_from_40_m_within_20_percent_of_the_geometric_time(
    world: CoopSitl,
) -> None:
    took_s, separation, predicted = checked_meet(world, CoopCommand.MEET_MIDPOINT)
    print(
        f"midpoint: met in {took_s:.1f} s (predicted {predicted:.1f} s), {separation:.2f} m apart"
    )
    assert separation <= 1.0
    assert abs(took_s - predicted) <= 0.2 * predicted
    assert _rover_mode(world) == ROVER_HOLD  # met: the rover holds


def test_meet_in_minimum_time_at_least_3x_faster_than_the_midpoint(world: CoopSitl) -> None:
    v = world.params.vehicles
    midpoint_s = geo.midpoint_time_s(
        (0, 0), (START_DISTANCE_M, 0), v.rover_speed_mps, v.drone_speed_mps
    )
    took_s, separation, predicted = checked_meet(world, CoopCommand.MEET_MIN_TIME)
    print(
        f"minimum time: met in {took_s:.1f} s (predicted {predicted:.1f} s), {separation:.2f} m "
        f"apart; {midpoint_s / took_s:.1f}x faster than the midpoint's {midpoint_s:.1f} s"
    )
    assert separation <= 1.0
    assert midpoint_s / took_s >= 3.0


def test_a_gcs_starts_and_stops_behaviours_by_command_long_with_the_protocols_acks(
    world: CoopSitl,
) -> None:
    drone_sysid = world.params.vehicles.drone_sysid
    cases = [
        (MAV_CMD_DO_FOLLOW, drone_sysid, MAV_RESULT_ACCEPTED, "rover_follows_drone started"),
        (MAV_CMD_DO_FOLLOW, 0, MAV_RESULT_ACCEPTED, "rover_follows_drone stopped"),
        (MAV_CMD_DO_FOLLOW, 7, MAV_RESULT_DENIED, None),  # no link to system 7
        (MAV_CMD_COOP, CoopCommand.DRONE_FOLLOWS_ROVER, MAV_RESULT_ACCEPTED,
         "drone_follows_rover started"),
        (MAV_CMD_COOP, CoopCommand.MEET_MIDPOINT, MAV_RESULT_ACCEPTED, "meet_midpoint started"),
        (MAV_CMD_COOP, 9, MAV_RESULT_UNSUPPORTED, None),  # names no behaviour
        (MAV_CMD_COOP, CoopCommand.STOP, MAV_RESULT_ACCEPTED, "meet_midpoint stopped"),
    ]  # fmt: skip
    for command, param1, result, text in cases:
        n = len(world.texts)
        assert world.command(command, float(param1)) == result, (command, param1)
        if text is not None:
            world.run_until(lambda n=n, text=text: bool(world.said(text, n)), 2.0)
            assert world.said(text, n), (text, world.texts[n:])
    # The switch from following to the meeting was said as such.
    assert world.said("drone_follows_rover stopped: switching to meet_midpoint")
    # Stopped: the rover holds. The GCS hears the mode in the rover's next HEARTBEAT (1 Hz,
    # params/sim/bridge.yaml), so up to a second after the switch: half a second missed it in
    # about one run in ten.
    world.run_until(lambda: _rover_mode(world) == ROVER_HOLD, 1.5)
    assert _rover_mode(world) == ROVER_HOLD


def _square(side_m: float, s_m: float, origin: geo.Point) -> tuple[geo.Point, geo.Point]:
    """Point and unit direction at arc length `s_m` along a square N, E, S, W from origin."""
    legs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    s = s_m % (4 * side_m)
    p = origin
    for d in legs:
        run = min(s, side_m)
        p = (p[0] + d[0] * run, p[1] + d[1] * run)
        if s <= side_m:
            return p, d
        s -= side_m
    return p, legs[-1]


def test_drone_follows_rover_round_a_square_with_distance_error_rms_under_half_a_metre(
    world: CoopSitl,
) -> None:
    place_drone(world, 2.0, 2.0)
    ref = world.reference
    rover = world.rover.fix(ref) if ref else None
    assert ref is not None and rover is not None
    n = len(world.texts)
    assert world.coop(CoopCommand.DRONE_FOLLOWS_ROVER) == MAV_RESULT_ACCEPTED
    world.run_until(lambda: world.separation_m() < 0.2, 20.0)
    hb = world.rover.heartbeat
    assert hb is not None
    world.rover.set_mode(hb.flavour, ROVER_GUIDED)  # the leader is driven from the GCS
    world.run_until(lambda: _rover_mode(world) == ROVER_GUIDED, 3.0)
    side = 4.0
    errors: list[float] = []
    origin = rover.ne
    for corner in [(side, 0.0), (side, side), (0.0, side), (0.0, 0.0)]:
        c = (origin[0] + corner[0], origin[1] + corner[1])
        world.rover.send_ground_target(ref, *c, 191)

        def reached(c: geo.Point = c) -> bool:
            fix = world.rover.fix(ref)
            return fix is not None and math.dist(fix.ne, c) < 0.6

        t_end = world.clock.now_s() + 40.0
        while not reached() and world.clock.now_s() < t_end:
            world.wait(0.1)
            errors.append(world.separation_m())  # the offset is zero: right over the rover
        assert reached(), f"rover did not reach {c}"
    rms = float(np.sqrt(np.mean(np.square(errors))))
    print(f"drone follows rover: distance error RMS {rms:.2f} m over {len(errors)} samples")
    assert not world.said("stopped", n), world.texts[n:]
    assert rms <= 0.5


def test_rover_follows_drone_round_a_square_keeping_the_standoff_through_the_turns(
    world: CoopSitl,
) -> None:
    standoff = world.params.follow.standoff_m
    place_drone(world, standoff, 0.0)
    ref = world.reference
    drone = world.drone.fix(ref) if ref else None
    assert ref is not None and drone is not None
    n = len(world.texts)
    assert world.command(MAV_CMD_DO_FOLLOW, float(world.params.vehicles.drone_sysid)) == 0
    # The standoff point stays behind the drone on its course and swings round it on the
    # standoff circle when it turns (companion.coop.core._rover_follows), so the rover keeps
    # its distance through the turns. The rover starts facing wherever the previous test left
    # it (west): it pivots north while the drone sets off and lags up to 1 m, so the RMS is
    # taken once it has caught up (10-11 s in). Three runs: closest 2.93-2.95 m from the
    # start, RMS 0.11-0.12 m after convergence (0.23 m counted from 3 s in, the catch-up
    # included), farthest 3.43 m, just after each corner. The line-of-sight law it replaced cut
    # each corner toward the drone, to 1.7 m, RMS 0.28-0.46 m from 3 s in.
    speed, side = 0.35, 8.0
    t0 = world.clock.now_s()
    samples: list[tuple[float, float]] = []  # (time since the start, distance error)
    while world.clock.now_s() - t0 < 4 * side / speed:
        p, d = _square(side, (world.clock.now_s() - t0) * speed, drone.ne)
        world.drone.send_drone_target(ref, DroneTarget(p, HEIGHT_M, (d[0] * speed, d[1] * speed)))
        world.wait(0.1)
        samples.append((world.clock.now_s() - t0, world.separation_m() - standoff))
    # Converged: the first time within 0.1 m of the standoff from 3 s in, on the first side.
    converged_s = next(t for t, e in samples if t > 3.0 and abs(e) <= 0.1)
    errors = [e for t, e in samples if t >= converged_s]
    rms = float(np.sqrt(np.mean(np.square(errors))))
    closest = standoff + min(e for _, e in samples)  # from the start
    farthest = standoff + max(errors)
    print(
        f"rover follows drone: distance error RMS {rms:.2f} m over {len(errors)} samples "
        f"from {converged_s:.1f} s, farthest {farthest:.2f} m from then, closest "
        f"{closest:.2f} m from the start (standoff {standoff:.1f} m)"
    )
    assert not world.said("stopped", n), world.texts[n:]
    assert converged_s < side / speed
    assert closest >= 0.8 * standoff
    assert rms <= 0.2
    # The target changed every update for 91 s: the behaviour's start was said, no target.
    assert not world.said("guided target", n)
    assert len(world.said("coop:", n)) == 1, world.texts[n:]
