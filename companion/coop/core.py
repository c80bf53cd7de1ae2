"""The cooperative behaviours as one pure step: positions and link ages in, targets out.

`step(state, inputs, params) -> (state, output)` each update. Behaviours (README.md): rover
follows drone (a standoff point behind the drone on its course, swung round it at a bounded rate
when it turns, tracked with its velocity fed forward, `_rover_follows`), drone follows rover
(height and offset, the rover's velocity fed forward), meet at the midpoint (both at the slower
one's speed, the midpoint recomputed each update), meet in minimum time (both at full speed to
the point of equal arrival, recomputed each update). Safety, every update: drone targets no
lower than the altitude floor and no higher than the ceiling; every target, the rover's and the
drone's, inside the autopilot's geofence (the zones the companion downloaded,
`CoopInputs.fence`): a point outside is moved back toward the rover until it is in (said once,
when that starts), refused when the rover itself is outside (the behaviour stops); a behaviour
that moves the drone does not start while the drone is below the floor; on loss of either link
the behaviour stops, the rover is told to hold and the drone gets no more targets, so its own
failsafe takes over. NED about home; heights positive up.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

from companion.coop import geometry as geo
from companion.coop.params import CoopParams
from companion.mission.fence import Fence

__all__ = [
    "Behaviour",
    "CoopInputs",
    "CoopOutput",
    "CoopState",
    "DroneTarget",
    "VehicleFix",
    "start",
    "step",
    "stop",
]

SEVERITY_WARNING = 4  # MAV_SEVERITY
SEVERITY_INFO = 6


class Behaviour(enum.Enum):
    OFF = "off"
    ROVER_FOLLOWS_DRONE = "rover_follows_drone"
    DRONE_FOLLOWS_ROVER = "drone_follows_rover"
    MEET_MIDPOINT = "meet_midpoint"
    MEET_MIN_TIME = "meet_min_time"


_MOVES_DRONE = (Behaviour.DRONE_FOLLOWS_ROVER, Behaviour.MEET_MIDPOINT, Behaviour.MEET_MIN_TIME)


@dataclass(frozen=True)
class VehicleFix:
    north_m: float
    east_m: float
    height_m: float = 0.0  # above home
    vel_north_mps: float = 0.0
    vel_east_mps: float = 0.0

    @property
    def ne(self) -> geo.Point:
        return (self.north_m, self.east_m)

    @property
    def ground_speed_mps(self) -> float:
        return math.hypot(self.vel_north_mps, self.vel_east_mps)


@dataclass(frozen=True)
class DroneTarget:
    """Position (north, east, height) with velocity feed-forward, or a velocity alone."""

    position_ne_m: geo.Point | None
    height_m: float
    velocity_ne_mps: geo.Point | None


@dataclass(frozen=True)
class CoopInputs:
    t_s: float
    rover: VehicleFix | None
    drone: VehicleFix | None
    rover_age_s: float  # since the rover's last position (math.inf: never)
    drone_age_s: float
    # The autopilot's geofence, NE about home (empty: none).
    fence: Fence = field(default_factory=Fence)


@dataclass(frozen=True)
class CoopState:
    behaviour: Behaviour = Behaviour.OFF
    started_t_s: float = 0.0
    met_t_s: float | None = None
    pending: str | None = None  # a start that waits for its first check
    fence_moved: bool = False  # the last targets were moved inside the fence
    # Rover follows drone: the bearing of the rover's standoff point from the drone (clockwise
    # from north; None until the first update) and the time it was last swung.
    follow_bearing_rad: float | None = None
    follow_t_s: float = 0.0


@dataclass(frozen=True)
class CoopOutput:
    rover_target_ne_m: geo.Point | None = None
    # The rover's speed to its target (None: the companion's cruise speed), and whether it
    # stops there (False: a moving aim point it drives through, the follow law's).
    rover_speed_mps: float | None = None
    rover_stop_at_target: bool = True
    rover_hold: bool = False  # stop the rover now (switch it to HOLD)
    drone_target: DroneTarget | None = None
    texts: tuple[tuple[int, str], ...] = ()
    meeting_point_ne_m: geo.Point | None = None
    separation_m: float = math.nan


def start(behaviour: Behaviour, t_s: float) -> CoopState:
    return CoopState(behaviour, t_s, None, "start")


def stop(state: CoopState, why: str) -> tuple[CoopState, CoopOutput]:
    text = f"coop: {state.behaviour.value} stopped: {why}; rover holds"
    return CoopState(), CoopOutput(rover_hold=True, texts=((SEVERITY_WARNING, text),))


def _links_lost(inputs: CoopInputs, params: CoopParams) -> str | None:
    link = params.link
    if inputs.rover is None or inputs.rover_age_s > link.rover_timeout_s:
        return "rover link lost"
    if inputs.drone is None or inputs.drone_age_s > link.drone_timeout_s:
        return "drone link lost"
    return None


class _OutsideFenceError(Exception):
    """A target cannot be put inside the fence (the rover is outside it)."""


class _Fencer:
    """Keeps one update's targets in the fence, anchored at the rover; remembers a move."""

    def __init__(self, fence: Fence, rover: geo.Point) -> None:
        self.fence, self.rover, self.moved = fence, rover, False

    def __call__(self, p: geo.Point) -> geo.Point:
        q, moved = geo.fenced(self.fence, self.rover, p)
        if q is None:
            raise _OutsideFenceError
        self.moved = self.moved or moved
        return q


def _height(h: float, params: CoopParams) -> float:
    s = params.safety
    return min(max(h, s.altitude_floor_m), s.fence_alt_max_m)


def step(state: CoopState, inputs: CoopInputs, params: CoopParams) -> tuple[CoopState, CoopOutput]:
    if state.behaviour is Behaviour.OFF:
        return state, CoopOutput()
    # A start before both vehicles have been heard waits for them, up to the link timeout.
    unheard = inputs.rover is None or inputs.drone is None
    patience_s = max(params.link.rover_timeout_s, params.link.drone_timeout_s)
    if state.pending is not None and unheard and inputs.t_s - state.started_t_s <= patience_s:
        return state, CoopOutput()
    lost = _links_lost(inputs, params)
    if lost is not None:
        return stop(state, lost)
    rover, drone = inputs.rover, inputs.drone
    assert rover is not None and drone is not None  # _links_lost checked both
    texts: list[tuple[int, str]] = []
    if state.pending is not None:
        floor = params.safety.altitude_floor_m
        if state.behaviour in _MOVES_DRONE and drone.height_m < floor:
            return stop(state, f"drone below the {floor:.1f} m floor (take off first)")
        texts.append((SEVERITY_INFO, f"coop: {state.behaviour.value} started"))
        state = replace(state, pending=None)
    separation = geo.distance_m(rover.ne, drone.ne)
    fence = _Fencer(inputs.fence, rover.ne)
    try:
        if state.behaviour is Behaviour.ROVER_FOLLOWS_DRONE:
            bearing, out = _rover_follows(state, inputs, rover, drone, params, fence)
            state = replace(state, follow_bearing_rad=bearing, follow_t_s=inputs.t_s)
        else:
            out = _behaviour(state, rover, drone, params, fence)
    except _OutsideFenceError:
        return stop(state, "rover outside the fence")
    if fence.moved != state.fence_moved:
        if fence.moved:
            texts.append((SEVERITY_WARNING, "coop: target outside the fence, moved inside"))
        state = replace(state, fence_moved=fence.moved)
    if state.behaviour in (Behaviour.MEET_MIDPOINT, Behaviour.MEET_MIN_TIME):
        if state.met_t_s is None and separation <= params.meet.meet_radius_m:
            took = inputs.t_s - state.started_t_s
            texts.append((SEVERITY_INFO, f"coop: met in {took:.1f} s, {separation:.2f} m apart"))
            state = replace(state, met_t_s=inputs.t_s)
        if state.met_t_s is not None:
            # Met: both stay where they are (the drone is by the rover, so in the fence).
            hover, _ = geo.fenced(inputs.fence, rover.ne, drone.ne)
            h = _height(params.meet.drone_height_m, params)
            out = replace(
                out,
                rover_target_ne_m=None,
                rover_hold=True,
                drone_target=DroneTarget(hover, h, None) if hover is not None else None,
            )
    return state, replace(out, texts=tuple(texts), separation_m=separation)


def _behaviour(
    state: CoopState, rover: VehicleFix, drone: VehicleFix, params: CoopParams, fence: _Fencer
) -> CoopOutput:
    v = params.vehicles
    b = state.behaviour
    if b is Behaviour.DRONE_FOLLOWS_ROVER:
        f = params.follow
        over = (rover.north_m + f.drone_offset_north_m, rover.east_m + f.drone_offset_east_m)
        over_target = DroneTarget(
            fence(over),
            _height(f.drone_height_m, params),
            (rover.vel_north_mps, rover.vel_east_mps),
        )
        return CoopOutput(drone_target=over_target)
    if b is Behaviour.MEET_MIDPOINT:
        point = fence(geo.midpoint(rover.ne, drone.ne))
        drone_speed = min(v.rover_speed_mps, v.drone_speed_mps)
    else:
        point = fence(geo.min_time_point(rover.ne, drone.ne, v.rover_speed_mps, v.drone_speed_mps))
        drone_speed = v.drone_speed_mps
    velocity = geo.toward(drone.ne, point, drone_speed, params.meet.approach_gain_per_s)
    h = _height(params.meet.drone_height_m, params)
    return CoopOutput(
        rover_target_ne_m=point,
        drone_target=DroneTarget(None, h, velocity),
        meeting_point_ne_m=point,
    )


def _rover_follows(
    state: CoopState,
    inputs: CoopInputs,
    rover: VehicleFix,
    drone: VehicleFix,
    params: CoopParams,
    fence: _Fencer,
) -> tuple[float, CoopOutput]:
    """(bearing, output): the rover holds a standoff point on the circle of `standoff_m` about
    the drone, behind it on its course (PX4 follow-me's offset relative to the target's course;
    ArduPilot's FOLL_OFS_TYPE 1 with the course for the heading). The point's bearing from the
    drone starts where the rover is (AP_Follow's offsets taken from the first distance) and
    swings toward behind the drone's course at most `swing_rate_radps`, so at the drone's turns
    the point goes round the drone on the circle rather than through it; held while the drone is
    slower than `leader_stopped_mps` (no course). The rover's desired velocity is the point's
    plus `distance_gain_per_s` × its position error (geometry.pursuit_velocity); its target is an
    aim point `aim_distance_m` along it, driven through at its speed (capped at the rover's), so
    it never stops and pivots at each update. Inside the standoff it closes on the drone no
    faster than the drone draws away (geometry.without_approach). A desired speed below
    `min_speed_mps` holds the rover where it is; so does a stopped drone within the standoff
    (the rover does not back away from a drone that has stopped)."""
    f = params.follow
    # The drone's position projected to now on its velocity, as ArduPilot's AP_Follow does:
    # the fix is up to one telemetry period old (10 Hz: 0.035 m at 0.35 m/s).
    age = min(max(inputs.drone_age_s, 0.0), params.link.drone_timeout_s)
    leader = (drone.north_m + drone.vel_north_mps * age, drone.east_m + drone.vel_east_mps * age)
    stopped = drone.ground_speed_mps < f.leader_stopped_mps
    leader_velocity = (0.0, 0.0) if stopped else (drone.vel_north_mps, drone.vel_east_mps)
    bearing, rate = state.follow_bearing_rad, 0.0
    if bearing is None:
        bearing = geo.bearing_rad(leader, rover.ne)
    elif not stopped:
        dt = max(inputs.t_s - state.follow_t_s, 0.0)
        behind = geo.wrap_pi(math.atan2(drone.vel_east_mps, drone.vel_north_mps) + math.pi)
        swung = geo.swing_toward(bearing, behind, f.swing_rate_radps * dt)
        rate = geo.wrap_pi(swung - bearing) / dt if dt > 0.0 else 0.0
        bearing = swung
    point = geo.offset_point(leader, bearing, f.standoff_m)
    point_velocity = geo.offset_point_velocity(leader_velocity, bearing, rate, f.standoff_m)
    velocity = geo.pursuit_velocity(rover.ne, point, point_velocity, f.distance_gain_per_s)
    inside = geo.distance_m(rover.ne, leader) <= f.standoff_m
    if inside:
        # Inside the standoff the distance to the drone never shrinks: the rover closes no
        # faster than the drone draws away (a lag behind the swinging point would otherwise
        # cut the circle's chord toward it), and backs off at least as fast as it comes.
        velocity = geo.without_approach(rover.ne, leader, leader_velocity, velocity)
    speed = math.hypot(*velocity)
    if speed < f.min_speed_mps or (stopped and inside):
        return bearing, CoopOutput(rover_target_ne_m=fence(rover.ne))  # stay
    aim = (
        rover.north_m + velocity[0] / speed * f.aim_distance_m,
        rover.east_m + velocity[1] / speed * f.aim_distance_m,
    )
    target = fence(aim)
    # An aim point moved back to the fence's edge is a point to stop at, not to drive through.
    return bearing, CoopOutput(
        rover_target_ne_m=target,
        rover_speed_mps=min(speed, params.vehicles.rover_speed_mps),
        rover_stop_at_target=fence.moved,
    )
