"""Tuning of the rover–drone cooperative behaviours (`params/tuning/coop.yaml`).

The geofence is the autopilot's own (downloaded by the companion, `companion.runtime.geofence`);
only its ceiling is here, as the fence plan type carries no altitude (FENCE_ALT_MAX).
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, integer, number, section

__all__ = [
    "CoopFollowParams",
    "CoopLinkParams",
    "CoopMeetParams",
    "CoopParams",
    "CoopSafetyParams",
    "CoopVehicleParams",
]


@dataclass(frozen=True)
class CoopVehicleParams:
    # The rover's figure must be the speed its companion drives at (companion.yaml
    # mission.cruise_speed_mps): the meeting geometry is planned with it.
    rover_speed_mps: float = number(0.5, "m/s", 0.05, 5.0, "rover speed limit (meeting plans)")
    drone_speed_mps: float = number(5.0, "m/s", 0.1, 30.0, "drone speed limit (meeting plans)")
    drone_sysid: int = integer(2, "", 1, 255, "MAVLink system id of the drone's autopilot")


@dataclass(frozen=True)
class CoopFollowParams:
    standoff_m: float = number(3.0, "m", 0.5, 100.0, "rover follows drone at this ground distance")
    # The rover's follow law (companion.coop.core._rover_follows): a standoff point behind the
    # drone on its course, swung round it at most swing_rate when the course turns (PX4
    # follow-me's filtered offset), tracked as ArduPilot's FOLL_POS_P: desired velocity = the
    # point's velocity + gain × position error.
    distance_gain_per_s: float = number(
        0.5, "1/s", 0.05, 5.0, "rover follow: speed added per metre of position error"
    )
    swing_rate_radps: float = number(
        6.0,
        "deg/s",
        0.5,
        90.0,
        "rover follow: the standoff point swings round the drone at most this fast when its "
        "course turns (the point's speed, drone's + standoff x rate, within the rover's)",
    )
    aim_distance_m: float = number(
        1.0,
        "m",
        0.2,
        20.0,
        "rover follow: the rover's target is put this far along its desired velocity "
        "(guidance steers to it, never stopping there)",
    )
    leader_stopped_mps: float = number(
        0.1, "m/s", 0.0, 5.0, "rover follow: drone slower than this counts as stopped"
    )
    min_speed_mps: float = number(
        0.05,
        "m/s",
        0.0,
        1.0,
        "rover follow: a desired speed below this holds the rover (the drone stopped: the "
        "rover stops within min_speed / gain of the standoff)",
    )
    drone_height_m: float = number(10.0, "m", 1.0, 500.0, "drone height above home when following")
    drone_offset_north_m: float = number(0.0, "m", -100.0, 100.0, "drone offset from the rover, N")
    drone_offset_east_m: float = number(0.0, "m", -100.0, 100.0, "drone offset from the rover, E")


@dataclass(frozen=True)
class CoopMeetParams:
    meet_radius_m: float = number(
        0.75, "m", 0.1, 20.0, "met when the horizontal separation is within this"
    )
    drone_height_m: float = number(10.0, "m", 1.0, 500.0, "drone height above home while meeting")
    approach_gain_per_s: float = number(
        1.0, "1/s", 0.1, 10.0, "drone approach: commanded speed = gain × distance, up to its cap"
    )


@dataclass(frozen=True)
class CoopSafetyParams:
    altitude_floor_m: float = number(
        5.0, "m", 0.5, 500.0, "drone never commanded below this height above home"
    )
    fence_alt_max_m: float = number(
        50.0, "m", 2.0, 10000.0, "drone never commanded above this height (FENCE_ALT_MAX)"
    )


@dataclass(frozen=True)
class CoopLinkParams:
    rover_timeout_s: float = number(
        0.5, "s", 0.1, 30.0, "no rover position this long: link lost, behaviour stops"
    )
    drone_timeout_s: float = number(
        0.5, "s", 0.1, 30.0, "no drone position this long: link lost, behaviour stops"
    )
    update_rate_hz: float = number(10.0, "Hz", 0.5, 50.0, "targets computed and sent this often")
    heartbeat_rate_hz: float = number(
        1.0, "Hz", 0.2, 10.0, "our GCS HEARTBEAT rate on the drone link (its failsafe watches it)"
    )
    mode_retry_s: float = number(
        1.0, "s", 0.1, 10.0, "a mode asked of a vehicle again this often until it reports it"
    )


@dataclass(frozen=True)
class CoopParams:
    vehicles: CoopVehicleParams = section(CoopVehicleParams)
    follow: CoopFollowParams = section(CoopFollowParams)
    meet: CoopMeetParams = section(CoopMeetParams)
    safety: CoopSafetyParams = section(CoopSafetyParams)
    link: CoopLinkParams = section(CoopLinkParams)

    def __post_init__(self) -> None:
        f, v = self.follow, self.vehicles
        if f.min_speed_mps >= v.rover_speed_mps:
            raise ParamError(
                f"follow.min_speed_mps ({f.min_speed_mps}) must be below "
                f"vehicles.rover_speed_mps ({v.rover_speed_mps}): the rover would never follow"
            )
        s = self.safety
        if s.altitude_floor_m >= s.fence_alt_max_m:
            raise ParamError(
                f"safety.altitude_floor_m ({s.altitude_floor_m}) must be below "
                f"safety.fence_alt_max_m ({s.fence_alt_max_m})"
            )
