"""The cooperation cores: meeting geometry in closed form, behaviours, safety and link loss."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.coop import geometry as geo
from companion.coop.core import (
    Behaviour,
    CoopInputs,
    CoopOutput,
    CoopState,
    VehicleFix,
    start,
    step,
)
from companion.coop.params import CoopParams
from companion.mission.fence import Circle, Fence, Polygon, path_inside
from companion.params import defaults, load_named
from companion.params.loader import replace_value
from companion.params.schema import ParamError

P = defaults(CoopParams)
coord = st.floats(-500.0, 500.0)


def test_params_file_matches_the_schema_defaults() -> None:
    assert load_named("tuning/coop.yaml", CoopParams) == P


def test_a_follow_min_speed_at_the_rovers_speed_limit_is_refused() -> None:
    with pytest.raises(ParamError, match="min_speed_mps"):
        replace_value(P, "follow.min_speed_mps", P.vehicles.rover_speed_mps)


def test_min_time_point_with_a_10x_faster_drone_is_a_eleventh_of_the_way() -> None:
    p = geo.min_time_point((0.0, 0.0), (44.0, 0.0), 0.5, 5.0)
    assert p == pytest.approx((4.0, 0.0))
    t_mid = geo.midpoint_time_s((0.0, 0.0), (40.0, 0.0), 0.5, 5.0)
    t_min = geo.min_time_s((0.0, 0.0), (40.0, 0.0), 0.5, 5.0)
    assert t_mid == pytest.approx(40.0)
    assert t_mid / t_min == pytest.approx(5.5)


@given(coord, coord, coord, coord, st.floats(0.1, 5.0), st.floats(0.1, 30.0))
def test_min_time_point_is_reached_by_both_at_once_and_no_point_on_the_line_is_sooner(
    rn: float, re: float, dn: float, de: float, vr: float, vd: float
) -> None:
    r, d = (rn, re), (dn, de)
    p = geo.min_time_point(r, d, vr, vd)
    t = geo.min_time_s(r, d, vr, vd)
    assert geo.distance_m(r, p) / vr == pytest.approx(t, abs=1e-6)
    assert geo.distance_m(d, p) / vd == pytest.approx(t, abs=1e-6)
    for k in (0.0, 0.25, 0.5, 0.75, 1.0):
        q = (r[0] + (d[0] - r[0]) * k, r[1] + (d[1] - r[1]) * k)
        assert max(geo.distance_m(r, q) / vr, geo.distance_m(d, q) / vd) >= t - 1e-6


# The autopilot's fence as the companion builds it: a 30 m square keep-in zone about home
# (north and east from -30 m to 30 m) with a 4 m exclusion circle at (15, 15).
SQUARE = Polygon(((-30.0, -30.0), (30.0, -30.0), (30.0, 30.0), (-30.0, 30.0)), True)
FENCE = Fence((SQUARE,), (Circle((15.0, 15.0), 4.0, False),))


def test_standoff_point() -> None:
    assert geo.standoff_point((0.0, 0.0), (10.0, 0.0), 3.0) == pytest.approx((7.0, 0.0))
    assert geo.standoff_point((0.0, 0.0), (2.0, 0.0), 3.0) == (0.0, 0.0)


def test_fenced_keeps_a_point_inside_and_moves_one_outside_back_to_the_edge() -> None:
    assert geo.fenced(FENCE, (0.0, 0.0), (20.0, -5.0)) == ((20.0, -5.0), False)
    assert geo.fenced(Fence(), (0.0, 0.0), (500.0, 0.0)) == ((500.0, 0.0), False)
    moved, was_moved = geo.fenced(FENCE, (0.0, 0.0), (60.0, 0.0))
    assert was_moved and moved is not None
    assert moved == pytest.approx((30.0, 0.0), abs=1e-6) and moved[0] <= 30.0
    # A path through the exclusion circle stops short of it.
    moved, was_moved = geo.fenced(FENCE, (0.0, 0.0), (25.0, 25.0))
    assert was_moved and moved is not None
    assert math.dist(moved, (15.0, 15.0)) == pytest.approx(4.0, abs=1e-6)
    assert geo.fenced(FENCE, (40.0, 0.0), (0.0, 0.0)) == (None, True)  # the anchor outside


@given(coord, coord)
def test_a_fenced_point_and_its_path_from_the_rover_are_always_in_the_fence(
    n: float, e: float
) -> None:
    p, _ = geo.fenced(FENCE, (-10.0, 5.0), (n, e))
    assert p is not None and path_inside(FENCE, (-10.0, 5.0), p)


def _inputs(
    rover: VehicleFix | None, drone: VehicleFix | None, t_s: float = 1.0, drone_age_s: float = 0.0
) -> CoopInputs:
    return CoopInputs(t_s, rover, drone, 0.0, drone_age_s)


ROVER = VehicleFix(0.0, 0.0, 0.4, 0.3, 0.0)
DRONE = VehicleFix(40.0, 0.0, 10.0)


def test_midpoint_both_go_to_the_midpoint_the_drone_at_the_rovers_speed() -> None:
    _, out = step(start(Behaviour.MEET_MIDPOINT, 0.0), _inputs(ROVER, DRONE), P)
    assert out.rover_target_ne_m == pytest.approx((20.0, 0.0))
    assert out.drone_target is not None and out.drone_target.position_ne_m is None
    assert out.drone_target.velocity_ne_mps == pytest.approx((-0.5, 0.0))
    assert out.drone_target.height_m == P.meet.drone_height_m
    assert any("started" in t for _, t in out.texts)


def test_min_time_the_drone_flies_at_its_own_limit() -> None:
    _, out = step(start(Behaviour.MEET_MIN_TIME, 0.0), _inputs(ROVER, DRONE), P)
    assert out.meeting_point_ne_m == pytest.approx((40.0 / 11.0, 0.0))
    assert out.drone_target is not None and out.drone_target.velocity_ne_mps is not None
    assert math.hypot(*out.drone_target.velocity_ne_mps) == pytest.approx(5.0)


def test_meeting_ends_when_within_the_radius_and_both_then_hold() -> None:
    state = start(Behaviour.MEET_MIDPOINT, 0.0)
    near = VehicleFix(0.5, 0.0, 10.0)
    state, out = step(state, _inputs(ROVER, near, t_s=42.0), P)
    assert state.met_t_s == 42.0
    assert out.rover_hold and out.rover_target_ne_m is None
    assert out.drone_target is not None and out.drone_target.position_ne_m == (0.5, 0.0)
    assert any("met in 42.0 s, 0.50 m apart" in t for _, t in out.texts)


def _follow(drone: VehicleFix, age_s: float = 0.0, fence: Fence | None = None) -> CoopOutput:
    state = start(Behaviour.ROVER_FOLLOWS_DRONE, 0.0)
    inputs = CoopInputs(1.0, ROVER, drone, 0.0, age_s, fence or Fence())
    _, out = step(state, inputs, P)
    return out


def test_rover_follows_a_moving_drone_through_an_aim_point_at_the_follow_speed() -> None:
    f = P.follow
    # Drone 3.2 m ahead, driving north at 0.3 m/s: 0.3 + 0.5 * 0.2 = 0.4 m/s, straight on.
    out = _follow(VehicleFix(3.2, 0.0, 10.0, 0.3, 0.0))
    assert out.rover_target_ne_m == pytest.approx((f.aim_distance_m, 0.0))
    assert out.rover_speed_mps == pytest.approx(0.3 + f.distance_gain_per_s * 0.2)
    assert out.rover_stop_at_target is False
    # Far behind: the speed is the rover's limit.
    out = _follow(VehicleFix(20.0, 0.0, 10.0, 0.3, 0.0))
    assert out.rover_speed_mps == P.vehicles.rover_speed_mps
    # The drone turned east at the standoff: the rover turns with it (its velocity fed
    # forward) rather than aim at it and cut inside the turn.
    out = _follow(VehicleFix(3.0, 0.0, 10.0, 0.0, 0.3))
    assert out.rover_target_ne_m == pytest.approx((0.0, f.aim_distance_m))
    assert out.rover_speed_mps == pytest.approx(0.3)
    # Inside the standoff with the drone driving on, the rover drives on too, slower.
    out = _follow(VehicleFix(2.8, 0.0, 10.0, 0.3, 0.0))
    assert out.rover_speed_mps == pytest.approx(0.3 - f.distance_gain_per_s * 0.2)


def test_the_drone_fix_is_projected_to_now_on_its_velocity() -> None:
    # 3.0 m ahead 0.2 s ago at 0.5 m/s north: 3.1 m now.
    out = _follow(VehicleFix(3.0, 0.0, 10.0, 0.5, 0.0), age_s=0.2)
    assert out.rover_speed_mps == pytest.approx(0.5 * 1.0)  # 0.5 + 0.5 * 0.1, capped at 0.5
    out = _follow(VehicleFix(3.0, 0.0, 10.0, 0.2, 0.0), age_s=0.2)
    assert out.rover_speed_mps == pytest.approx(0.2 + P.follow.distance_gain_per_s * 0.04)


def test_rover_stops_at_the_standoff_of_a_stopped_drone_and_stays_inside_it() -> None:
    f = P.follow
    # Stopped 3.6 m away (its hover drift below leader_stopped_mps): on at gain x error.
    out = _follow(VehicleFix(3.6, 0.0, 10.0, 0.05, 0.0))
    assert out.rover_target_ne_m == pytest.approx((f.aim_distance_m, 0.0))
    assert out.rover_speed_mps == pytest.approx(f.distance_gain_per_s * 0.6)
    # Within min_speed / gain of the standoff: stays where it is.
    out = _follow(VehicleFix(3.0 + 0.9 * f.min_speed_mps / f.distance_gain_per_s, 0.0, 10.0))
    assert out.rover_target_ne_m == ROVER.ne and out.rover_speed_mps is None
    # Inside the standoff of a stopped drone: stays (no backing away from it).
    out = _follow(VehicleFix(2.0, 0.0, 10.0))
    assert out.rover_target_ne_m == ROVER.ne and out.rover_stop_at_target


def test_a_follow_aim_point_beyond_the_fence_is_moved_to_its_edge_and_stopped_at() -> None:
    edge = Polygon(((-30.0, -30.0), (0.5, -30.0), (0.5, 30.0), (-30.0, 30.0)), True)
    rover_at_edge = Fence((edge,))
    out = _follow(VehicleFix(10.0, 0.0, 10.0, 0.3, 0.0), fence=rover_at_edge)
    assert out.rover_target_ne_m is not None
    assert out.rover_target_ne_m[0] == pytest.approx(0.5, abs=1e-6)
    assert out.rover_stop_at_target is True
    assert any("moved inside" in t for _, t in out.texts)


def test_drone_follows_rover_with_offset_height_and_the_rovers_velocity() -> None:
    p = replace_value(P, "follow.drone_offset_east_m", 2.0)
    _, out = step(start(Behaviour.DRONE_FOLLOWS_ROVER, 0.0), _inputs(ROVER, DRONE), p)
    t = out.drone_target
    assert t is not None
    assert t.position_ne_m == pytest.approx((0.0, 2.0))
    assert t.velocity_ne_mps == pytest.approx((0.3, 0.0))
    assert t.height_m == p.follow.drone_height_m
    assert out.rover_target_ne_m is None


def test_drone_heights_are_kept_between_the_floor_and_the_ceiling() -> None:
    low = replace_value(P, "follow.drone_height_m", 2.0)
    _, out = step(start(Behaviour.DRONE_FOLLOWS_ROVER, 0.0), _inputs(ROVER, DRONE), low)
    assert out.drone_target is not None
    assert out.drone_target.height_m == P.safety.altitude_floor_m
    high = replace_value(P, "follow.drone_height_m", 80.0)
    _, out = step(start(Behaviour.DRONE_FOLLOWS_ROVER, 0.0), _inputs(ROVER, DRONE), high)
    assert out.drone_target is not None
    assert out.drone_target.height_m == P.safety.fence_alt_max_m


def test_a_meeting_point_outside_the_fence_is_moved_inside_said_once_the_drone_aims_there() -> None:
    far = VehicleFix(100.0, 0.0, 10.0)  # midpoint (50, 0): outside the 30 m square
    state = start(Behaviour.MEET_MIDPOINT, 0.0)
    state, out = step(state, CoopInputs(1.0, ROVER, far, 0.0, 0.0, FENCE), P)
    assert out.rover_target_ne_m == pytest.approx((30.0, 0.0), abs=1e-6)
    assert out.meeting_point_ne_m == out.rover_target_ne_m
    assert out.drone_target is not None and out.drone_target.velocity_ne_mps is not None
    assert out.drone_target.velocity_ne_mps[0] < 0.0  # toward the moved point, south
    assert [t for _, t in out.texts if "fence" in t] == [
        "coop: target outside the fence, moved inside"
    ]
    state, out = step(state, CoopInputs(1.1, ROVER, far, 0.0, 0.0, FENCE), P)
    assert not out.texts and state.fence_moved  # said once, not every update


def test_drone_follows_rover_keeps_the_drone_over_the_fence_too() -> None:
    p = replace_value(P, "follow.drone_offset_north_m", 20.0)
    edge = VehicleFix(25.0, 0.0)
    inputs = CoopInputs(1.0, edge, DRONE, 0.0, 0.0, FENCE)
    _, out = step(start(Behaviour.DRONE_FOLLOWS_ROVER, 0.0), inputs, p)
    assert out.drone_target is not None and out.drone_target.position_ne_m is not None
    assert out.drone_target.position_ne_m == pytest.approx((30.0, 0.0), abs=1e-6)


def test_a_rover_outside_the_fence_refuses_the_behaviour_and_holds() -> None:
    inputs = CoopInputs(1.0, VehicleFix(40.0, 0.0), DRONE, 0.0, 0.0, FENCE)
    state, out = step(start(Behaviour.MEET_MIN_TIME, 0.0), inputs, P)
    assert state.behaviour is Behaviour.OFF and out.rover_hold and out.drone_target is None
    assert "rover outside the fence" in out.texts[-1][1]


def test_a_drone_behaviour_does_not_start_below_the_altitude_floor() -> None:
    grounded = VehicleFix(40.0, 0.0, 0.0)
    state, out = step(start(Behaviour.MEET_MIN_TIME, 0.0), _inputs(ROVER, grounded), P)
    assert state.behaviour is Behaviour.OFF
    assert out.rover_hold and out.drone_target is None
    assert "floor" in out.texts[0][1]
    # The rover following a landed drone is fine.
    state, _ = step(start(Behaviour.ROVER_FOLLOWS_DRONE, 0.0), _inputs(ROVER, grounded), P)
    assert state.behaviour is Behaviour.ROVER_FOLLOWS_DRONE


@pytest.mark.parametrize("which", ["rover", "drone"])
def test_either_link_lost_stops_the_behaviour_holds_the_rover_and_leaves_the_drone(
    which: str,
) -> None:
    state, _ = step(start(Behaviour.MEET_MIDPOINT, 0.0), _inputs(ROVER, DRONE), P)
    late = P.link.drone_timeout_s + 0.01 if which == "drone" else 0.0
    rover_age = P.link.rover_timeout_s + 0.01 if which == "rover" else 0.0
    inputs = CoopInputs(2.0, ROVER, DRONE, rover_age, late)
    state, out = step(state, inputs, P)
    assert state == CoopState()
    assert out.rover_hold
    assert out.drone_target is None and out.rover_target_ne_m is None
    assert f"{which} link lost" in out.texts[0][1]
    # Nothing more once stopped, even when the link comes back.
    state, out = step(state, _inputs(ROVER, DRONE, t_s=3.0), P)
    assert out.rover_hold is False and out.drone_target is None


def test_off_does_nothing() -> None:
    state, out = step(CoopState(), _inputs(None, None), P)
    assert state == CoopState() and out.rover_target_ne_m is None and not out.texts


def test_a_start_waits_for_both_vehicles_up_to_the_link_timeout() -> None:
    state = start(Behaviour.MEET_MIDPOINT, 0.0)
    state, out = step(state, CoopInputs(0.2, ROVER, None, 0.0, math.inf), P)
    assert state.behaviour is Behaviour.MEET_MIDPOINT and out == CoopOutput()
    state, out = step(state, CoopInputs(0.3, ROVER, DRONE, 0.0, 0.0), P)
    assert state.pending is None and out.rover_target_ne_m is not None
    late = start(Behaviour.MEET_MIDPOINT, 0.0)
    t = max(P.link.rover_timeout_s, P.link.drone_timeout_s) + 0.1
    late, out = step(late, CoopInputs(t, ROVER, None, 0.0, math.inf), P)
    assert late.behaviour is Behaviour.OFF and "drone link lost" in out.texts[0][1]
