"""Rover follows drone: the standoff point behind the drone on its course, swung round it at a
bounded rate, tracked with its velocity fed forward (companion.coop.core._rover_follows).

Closed loop on a point rover that drives at the commanded speed toward its aim point (no pivots:
the SITL test, tests/test_coop_sitl.py, has the real guidance and plant); the drone drives a
square, turns back on its track, and hovers.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.coop import geometry as geo
from companion.coop.core import Behaviour, CoopInputs, CoopState, VehicleFix, start, step
from companion.coop.params import CoopParams
from companion.params import defaults

P = defaults(CoopParams)
DT_S = 1.0 / P.link.update_rate_hz
angle = st.floats(-10.0, 10.0)


@given(angle, angle, st.floats(0.0, 4.0))
def test_swing_toward_turns_the_shorter_way_by_at_most_the_step(
    bearing: float, goal: float, step_rad: float
) -> None:
    swung = geo.swing_toward(bearing, goal, step_rad)
    turned = geo.wrap_pi(swung - bearing)
    error = geo.wrap_pi(goal - bearing)
    assert -math.pi < swung <= math.pi
    assert abs(turned) <= step_rad + 1e-9
    assert turned * error >= 0.0  # the shorter way
    if abs(error) <= step_rad:
        assert geo.wrap_pi(swung - goal) == pytest.approx(0.0, abs=1e-9)


@given(st.floats(-3.0, 3.0), st.floats(-0.5, 0.5), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_the_offset_points_velocity_is_its_derivative(
    bearing: float, rate: float, vn: float, ve: float
) -> None:
    h, r = 1e-6, 3.0

    def at(t: float) -> geo.Point:
        return geo.offset_point((vn * t, ve * t), bearing + rate * t, r)

    numeric = ((at(h)[0] - at(-h)[0]) / (2 * h), (at(h)[1] - at(-h)[1]) / (2 * h))
    assert geo.offset_point_velocity((vn, ve), bearing, rate, r) == pytest.approx(numeric, abs=1e-6)


def test_a_pursuer_closes_on_a_moving_point_at_the_gains_rate() -> None:
    # 2 m behind a point driving north at 0.3 m/s, gain 0.5/s: e(t) = 2 exp(-0.5 t).
    follower, point, dt = (0.0, 0.0), (2.0, 0.0), 0.01
    for _ in range(400):
        w = geo.pursuit_velocity(follower, point, (0.3, 0.0), 0.5)
        follower = (follower[0] + w[0] * dt, follower[1] + w[1] * dt)
        point = (point[0] + 0.3 * dt, point[1])
    assert geo.distance_m(follower, point) == pytest.approx(2.0 * math.exp(-2.0), rel=0.01)


@given(
    st.floats(-3.0, 3.0),
    st.floats(0.1, 2.9),
    *(st.floats(-1.0, 1.0) for _ in range(4)),
)
def test_inside_the_standoff_the_distance_to_the_drone_does_not_shrink(
    b: float, d: float, vn: float, ve: float, ln: float, le: float
) -> None:
    leader = geo.offset_point((0.0, 0.0), b, d)
    w = geo.without_approach((0.0, 0.0), leader, (ln, le), (vn, ve))
    u = (leader[0] / d, leader[1] / d)
    range_rate = (ln - w[0]) * u[0] + (le - w[1]) * u[1]
    assert range_rate >= -1e-9
    if (ln - vn) * u[0] + (le - ve) * u[1] >= 0.0:
        assert w == (vn, ve)  # not closing: untouched
    else:  # the sideways part kept
        assert -w[0] * u[1] + w[1] * u[0] == pytest.approx(-vn * u[1] + ve * u[0], abs=1e-9)


def test_a_rover_inside_the_standoff_behind_the_swinging_point_does_not_cut_toward_the_drone() -> (
    None
):
    # Drone 2.5 m north, driving east; the point swung to its west (bearing -90 deg): the
    # pursuit alone would drive the rover north-west, toward the drone.
    state = CoopState(Behaviour.ROVER_FOLLOWS_DRONE, 0.0, follow_bearing_rad=-math.pi / 2)
    drone = VehicleFix(2.5, 0.0, 10.0, 0.0, 0.3)
    _, out = step(state, CoopInputs(DT_S, VehicleFix(0.0, 0.0), drone, 0.0, 0.0), P)
    assert out.rover_target_ne_m is not None
    assert out.rover_target_ne_m[0] <= 1e-9  # no northward (approaching) component
    assert out.rover_target_ne_m[1] < 0.0  # on west, round toward the point


Flight = Callable[[float], tuple[geo.Point, geo.Point]]  # t -> (position, velocity)


def _square(side_m: float, speed_mps: float, start_ne: geo.Point) -> Flight:
    legs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]

    def at(t: float) -> tuple[geo.Point, geo.Point]:
        s = min(t * speed_mps, 4 * side_m)
        p = start_ne
        for d in legs:
            run = min(s, side_m)
            p = (p[0] + d[0] * run, p[1] + d[1] * run)
            if s <= side_m:
                v = (d[0] * speed_mps, d[1] * speed_mps) if t * speed_mps < 4 * side_m else (0, 0)
                return p, v
            s -= side_m
        return p, (0.0, 0.0)

    return at


def _fly(flight: Flight, duration_s: float) -> tuple[list[float], CoopState, geo.Point]:
    """Distances rover to drone each update, the final state and the rover's last position."""
    f = P.follow
    rover = (0.0, 0.0)
    state = start(Behaviour.ROVER_FOLLOWS_DRONE, 0.0)
    distances: list[float] = []
    for k in range(int(duration_s / DT_S)):
        t = k * DT_S
        p, v = flight(t)
        drone = VehicleFix(p[0], p[1], 10.0, v[0], v[1])
        inputs = CoopInputs(t, VehicleFix(rover[0], rover[1]), drone, 0.0, 0.0)
        state, out = step(state, inputs, P)
        assert not any("stopped" in text for _, text in out.texts)
        target, speed = out.rover_target_ne_m, out.rover_speed_mps
        assert target is not None
        if speed is not None:  # drive toward the aim point at the commanded speed
            d = geo.distance_m(rover, target)
            u = ((target[0] - rover[0]) / d, (target[1] - rover[1]) / d)
            rover = (rover[0] + u[0] * speed * DT_S, rover[1] + u[1] * speed * DT_S)
        distances.append(geo.distance_m(rover, p))
    assert f.standoff_m > 0.0
    return distances, state, rover


def test_round_a_square_the_rover_keeps_the_standoff_through_the_turns_and_ends_behind() -> None:
    standoff = P.follow.standoff_m
    flight = _square(8.0, 0.35, (standoff, 0.0))
    distances, state, rover = _fly(flight, 4 * 8.0 / 0.35 + 30.0)
    after = distances[int(3.0 / DT_S) :]
    rms = math.sqrt(sum((d - standoff) ** 2 for d in after) / len(after))
    assert min(after) >= 0.95 * standoff
    assert rms <= 0.15
    # The drone's last leg is west: the rover ends behind it, east of it, at the standoff.
    drone, _ = flight(1e9)
    assert state.follow_bearing_rad == pytest.approx(math.pi / 2, abs=0.02)
    assert geo.distance_m(rover, drone) == pytest.approx(standoff, abs=0.15)


def test_a_drone_turning_back_at_the_rover_is_circled_at_the_standoff_not_driven_under() -> None:
    standoff = P.follow.standoff_m

    def out_and_back(t: float) -> tuple[geo.Point, geo.Point]:
        # North 6 m at 0.3 m/s, then straight back south over its own track for 12 m.
        if t < 20.0:
            return (standoff + 0.3 * t, 0.0), (0.3, 0.0)
        return (standoff + 6.0 - 0.3 * (t - 20.0), 0.0), (-0.3, 0.0)

    distances, state, _ = _fly(out_and_back, 60.0)
    assert min(distances) >= 0.8 * standoff
    assert abs(state.follow_bearing_rad or 0.0) < 0.05  # now north of it: behind on its course


def test_a_hovering_drone_keeps_the_bearing_and_the_rover_stops_at_the_standoff() -> None:
    f = P.follow

    def north_then_hover(t: float) -> tuple[geo.Point, geo.Point]:
        if t < 10.0:
            return (f.standoff_m + 0.3 * t, 0.0), (0.3, 0.0)
        drift = 0.5 * f.leader_stopped_mps  # hover drift east, below the stopped threshold
        return (f.standoff_m + 3.0, 0.0), (0.0, drift)

    distances, state, rover = _fly(north_then_hover, 40.0)
    assert state.follow_bearing_rad == pytest.approx(math.pi, abs=1e-9)  # due south, held
    assert distances[-1] == pytest.approx(f.standoff_m, abs=f.min_speed_mps / f.distance_gain_per_s)
    assert abs(rover[1]) < 1e-9


def test_the_bearing_swings_at_most_the_swing_rate_per_update() -> None:
    f = P.follow
    rover = VehicleFix(0.0, 0.0)
    state = start(Behaviour.ROVER_FOLLOWS_DRONE, 0.0)
    state, _ = step(state, CoopInputs(0.0, rover, VehicleFix(3.0, 0.0, 10.0, 0.3, 0.0), 0, 0), P)
    assert state.follow_bearing_rad == pytest.approx(math.pi)  # where the rover is: south
    # The drone turns east: "behind" is now west, 90 degrees away; one update swings 0.6 deg.
    turned = VehicleFix(3.0, 0.0, 10.0, 0.0, 0.3)
    state, out = step(state, CoopInputs(DT_S, rover, turned, 0, 0), P)
    assert state.follow_bearing_rad is not None
    swung = geo.wrap_pi(state.follow_bearing_rad - math.pi)
    assert swung == pytest.approx(f.swing_rate_radps * DT_S)
    # The point moves west round the drone (at standoff x rate, 0.31 m/s) as fast as the drone
    # goes east (0.3 m/s): it stands still, and so does the rover, the drone passing on.
    assert abs(0.3 - f.standoff_m * f.swing_rate_radps) < f.min_speed_mps
    assert out.rover_target_ne_m == rover.ne and out.rover_speed_mps is None
