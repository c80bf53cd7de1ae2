"""Meeting and following geometry on the ground plane (north, east in metres about home).

Meeting at the midpoint: both cover half the distance D, so the meeting takes
T_mid = (D/2) / min(v_r, v_d) when both move at the slower one's speed (which keeps the
midpoint fixed while they close). Meeting in minimum time: both run at full speed along the
line joining them; the meeting time max(|P−r|/v_r, |P−d|/v_d) is least where the two are equal,
P = r + (d − r) v_r / (v_r + v_d), T_min = D / (v_r + v_d). With v_d = 10 v_r,
T_mid / T_min = (v_r + v_d) / (2 v_r) = 5.5.

Following: the follower holds a point on a circle of the standoff's radius about the leader,
at a bearing that swings round it at a bounded rate (`offset_point`, `swing_toward`); the point's
velocity (the leader's plus the swing's, `offset_point_velocity`) is fed forward with a gain on
the position error (`pursuit_velocity`); inside the standoff its closing speed is capped at the
leader's speed away from it, so the distance does not shrink (`without_approach`).

Every target is kept in the autopilot's geofence (`companion.mission.fence`, the zones the
companion downloads): `fenced` keeps a point whose straight path from an anchor (the rover)
stays in the fence, else moves it back along that path to the last point that does.
"""

from __future__ import annotations

import math

from companion.frames import wrap_pi
from companion.mission.fence import Fence, path_inside, point_inside

__all__ = [
    "Point",
    "bearing_rad",
    "distance_m",
    "fenced",
    "midpoint",
    "midpoint_time_s",
    "min_time_point",
    "min_time_s",
    "offset_point",
    "offset_point_velocity",
    "pursuit_velocity",
    "standoff_point",
    "swing_toward",
    "toward",
    "without_approach",
    "wrap_pi",
]

Point = tuple[float, float]


def distance_m(a: Point, b: Point) -> float:
    return math.hypot(b[0] - a[0], b[1] - a[1])


def midpoint(a: Point, b: Point) -> Point:
    return ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0)


def midpoint_time_s(
    rover: Point, drone: Point, rover_speed_mps: float, drone_speed_mps: float
) -> float:
    return distance_m(rover, drone) / 2.0 / min(rover_speed_mps, drone_speed_mps)


def min_time_point(
    rover: Point, drone: Point, rover_speed_mps: float, drone_speed_mps: float
) -> Point:
    share = rover_speed_mps / (rover_speed_mps + drone_speed_mps)
    return (rover[0] + (drone[0] - rover[0]) * share, rover[1] + (drone[1] - rover[1]) * share)


def min_time_s(rover: Point, drone: Point, rover_speed_mps: float, drone_speed_mps: float) -> float:
    return distance_m(rover, drone) / (rover_speed_mps + drone_speed_mps)


def standoff_point(follower: Point, leader: Point, standoff_m: float) -> Point:
    """The point `standoff_m` short of the leader on the line from the follower; where the
    follower is when already that close."""
    d = distance_m(follower, leader)
    if d <= standoff_m:
        return follower
    k = (d - standoff_m) / d
    return (
        follower[0] + (leader[0] - follower[0]) * k,
        follower[1] + (leader[1] - follower[1]) * k,
    )


def bearing_rad(origin: Point, p: Point) -> float:
    """Bearing of `p` from `origin`, clockwise from north (NE axes), in (−π, π]."""
    return math.atan2(p[1] - origin[1], p[0] - origin[0])


def swing_toward(bearing_rad: float, goal_rad: float, max_step_rad: float) -> float:
    """The bearing turned the shorter way toward `goal_rad`, by at most `max_step_rad`."""
    error = wrap_pi(goal_rad - bearing_rad)
    return wrap_pi(bearing_rad + max(-max_step_rad, min(max_step_rad, error)))


def offset_point(leader: Point, bearing_rad: float, distance_m: float) -> Point:
    """The point `distance_m` from the leader on `bearing_rad` (clockwise from north)."""
    return (
        leader[0] + distance_m * math.cos(bearing_rad),
        leader[1] + distance_m * math.sin(bearing_rad),
    )


def offset_point_velocity(
    leader_velocity_mps: Point, bearing_rad: float, bearing_rate_radps: float, distance_m: float
) -> Point:
    """Velocity of `offset_point`: the leader's plus the swing, d/dt of r·(cos β, sin β)."""
    swing = distance_m * bearing_rate_radps
    return (
        leader_velocity_mps[0] - swing * math.sin(bearing_rad),
        leader_velocity_mps[1] + swing * math.cos(bearing_rad),
    )


def pursuit_velocity(
    follower: Point, point: Point, point_velocity_mps: Point, gain_per_s: float
) -> Point:
    """The follower's desired ground velocity (north, east) to hold a moving point: the point's
    velocity fed forward plus `gain_per_s` × the position error (ArduPilot's follow mode:
    v = v_target + FOLL_POS_P · (p_target + offset − p)). The error obeys de/dt = −K·e while
    the follower can match the demand."""
    return (
        point_velocity_mps[0] + gain_per_s * (point[0] - follower[0]),
        point_velocity_mps[1] + gain_per_s * (point[1] - follower[1]),
    )


def without_approach(
    follower: Point, leader: Point, leader_velocity_mps: Point, velocity_mps: Point
) -> Point:
    """The follower's velocity with its closing speed on the leader capped at the leader's
    speed away from it, so the distance between them does not shrink (d|l − f|/dt ≥ 0)."""
    d = distance_m(follower, leader)
    if d == 0.0:
        return velocity_mps
    u = ((leader[0] - follower[0]) / d, (leader[1] - follower[1]) / d)
    closing = velocity_mps[0] * u[0] + velocity_mps[1] * u[1]
    excess = closing - (leader_velocity_mps[0] * u[0] + leader_velocity_mps[1] * u[1])
    if excess <= 0.0:
        return velocity_mps
    return (velocity_mps[0] - excess * u[0], velocity_mps[1] - excess * u[1])


def toward(origin: Point, target: Point, speed_mps: float, gain_per_s: float) -> Point:
    """Velocity (north, east) from `origin` to `target`: gain × distance, capped at speed."""
    d = distance_m(origin, target)
    if d == 0.0:
        return (0.0, 0.0)
    v = min(speed_mps, gain_per_s * d)
    return ((target[0] - origin[0]) / d * v, (target[1] - origin[1]) / d * v)


FENCE_BISECTIONS = 40  # halvings of the path: far below a millimetre on any real fence


def fenced(fence: Fence, anchor: Point, p: Point) -> tuple[Point | None, bool]:
    """(point, moved): `p` when the fence is empty or the straight path anchor→p stays in it;
    else the farthest point along that path that keeps it in the fence (moved); None when the
    anchor itself is outside. The path is in the fence up to its first exit and out after it
    (a prefix of a path in the fence is in the fence), so bisection finds that exit."""
    if fence.empty or path_inside(fence, anchor, p):
        return p, False
    if not point_inside(fence, anchor):
        return None, True

    def along(k: float) -> Point:
        return (anchor[0] + (p[0] - anchor[0]) * k, anchor[1] + (p[1] - anchor[1]) * k)

    inside, outside = 0.0, 1.0
    for _ in range(FENCE_BISECTIONS):
        k = 0.5 * (inside + outside)
        if path_inside(fence, anchor, along(k)):
            inside = k
        else:
            outside = k
    return along(inside), True
