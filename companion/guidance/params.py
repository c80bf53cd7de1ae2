"""Guidance tuning (`params/tuning/guidance.yaml`): L1 path following and manoeuvre logic."""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, choice, number, section

__all__ = ["GuidanceParams", "L1Params", "ManoeuvreParams", "PurePursuitParams"]


@dataclass(frozen=True)
class L1Params:
    # ArduPilot's AP_L1_Control: L1 = ζ T V / π with a floor; lateral acceleration
    # 4ζ² V² / L1 sin η. ζ = 1/√2 gives 4ζ² = 2, Park-Deyst-How's law a = 2 V² / L1 sin η.
    mode: str = choice(
        "period", ("period", "distance"), "L1 from period and damping, or a fixed distance"
    )
    period_s: float = number(6.0, "s", 1.0, 120.0, "L1 period T (mode period)")
    damping: float = number(0.70710678, "", 0.3, 2.0, "L1 damping ζ; the gain is 4ζ²")
    distance_m: float = number(1.5, "m", 0.1, 50.0, "fixed L1 distance (mode distance)")
    min_distance_m: float = number(0.3, "m", 0.05, 50.0, "L1 never shorter than this on a leg")
    capture_angle_rad: float = number(
        45.0, "deg", 5.0, 90.0, "steepest approach to the track from far off it"
    )
    behind_start_angle_rad: float = number(
        135.0, "deg", 90.0, 180.0, "behind the start point this far off the track: aim at it"
    )
    indecision_angle_rad: float = number(
        162.0, "deg", 90.0, 180.0, "beyond this |η| a flip of its sign is noise: keep turning"
    )
    min_speed_mps: float = number(
        0.1, "m/s", 0.01, 2.0, "below this ground speed the heading stands in for the course"
    )
    xtrack_i_gain_per_s: float = number(
        0.1, "1/s", 0.0, 1.0, "cross-track integrator gain (0 = off), as ArduPilot L1_XTRACK_I"
    )
    xtrack_i_window_rad: float = number(
        5.0, "deg", 0.1, 45.0, "integrate only while the track angle to the L1 point is below"
    )
    xtrack_i_limit_rad: float = number(5.73, "deg", 0.0, 30.0, "cross-track integrator clamp")


@dataclass(frozen=True)
class ManoeuvreParams:
    rotate_exit_rad: float = number(
        60.0, "deg", 1.0, 170.0, "ROTATE ends when |η| falls below this (thesis: 60°)"
    )
    rotate_enter_rad: float = number(
        90.0, "deg", 2.0, 179.0, "MOVE or APPROACH turns to ROTATE above this |η|"
    )
    rotate_rate_radps: float = number(60.0, "deg/s", 1.0, 180.0, "turn rate on the spot")
    cruise_speed_mps: float = number(0.5, "m/s", 0.01, 0.5, "MOVE speed (0.5 m/s competition cap)")
    turn_speed_floor: float = number(
        0.3, "", 0.0, 1.0, "MOVE speed scales with cos η down to this share of cruise (1 = off)"
    )
    max_yaw_rate_radps: float = number(60.0, "deg/s", 1.0, 180.0, "L1 yaw rate clamp")
    approach_radius_m: float = number(
        0.6, "m", 0.05, 20.0, "APPROACH within this of the final point"
    )
    approach_exit_radius_m: float = number(
        0.9, "m", 0.05, 30.0, "back to MOVE beyond this (hysteresis)"
    )
    approach_speed_mps: float = number(0.4, "m/s", 0.01, 0.5, "APPROACH speed ceiling")
    approach_min_speed_mps: float = number(
        0.05, "m/s", 0.005, 0.5, "APPROACH speed floor, so the rover arrives"
    )
    approach_decel_mps2: float = number(
        0.3, "m/s^2", 0.01, 5.0, "braking profile v = sqrt(2 a d) towards the stop radius"
    )
    stop_radius_m: float = number(0.02, "m", 0.005, 5.0, "STOP within this of the final point")
    steer_freeze_radius_m: float = number(
        0.2, "m", 0.005, 5.0, "APPROACH holds the heading within this of the final point"
    )
    stopped_speed_mps: float = number(
        0.05, "m/s", 0.001, 0.5, "at rest below this ground speed: a frozen APPROACH may STOP"
    )
    stop_exit_radius_m: float = number(
        0.3, "m", 0.01, 10.0, "STOP is left only when pushed beyond this"
    )

    def __post_init__(self) -> None:
        if not self.rotate_exit_rad < self.rotate_enter_rad:
            raise ParamError("rotate_exit must be below rotate_enter (hysteresis)")
        if not (
            self.stop_radius_m
            < self.stop_exit_radius_m
            < self.approach_radius_m
            < self.approach_exit_radius_m
        ):
            raise ParamError(
                "need stop_radius < stop_exit_radius < approach_radius < approach_exit_radius"
            )
        # Frozen, the rover stops abeam of the point, up to steer_freeze_radius to the side of
        # it: that must not count as pushed away from the STOP it then enters.
        if not self.stop_radius_m < self.steer_freeze_radius_m < self.stop_exit_radius_m:
            raise ParamError("need stop_radius < steer_freeze_radius < stop_exit_radius")
        if not self.approach_min_speed_mps <= self.approach_speed_mps <= self.cruise_speed_mps:
            raise ParamError("need approach_min_speed <= approach_speed <= cruise_speed")


@dataclass(frozen=True)
class PurePursuitParams:
    # PX4 rover pure pursuit (PP_LOOKAHD_GAIN, PP_LOOKAHD_MIN, PP_LOOKAHD_MAX defaults), kept
    # for comparison with L1; the rover's guidance is L1.
    lookahead_gain_s: float = number(1.0, "s", 0.01, 20.0, "lookahead = gain x speed")
    lookahead_min_m: float = number(1.0, "m", 0.05, 50.0, "lookahead floor")
    lookahead_max_m: float = number(10.0, "m", 0.1, 100.0, "lookahead ceiling")

    def __post_init__(self) -> None:
        if not self.lookahead_min_m <= self.lookahead_max_m:
            raise ParamError("lookahead_min must not exceed lookahead_max")


@dataclass(frozen=True)
class GuidanceParams:
    l1: L1Params = section(L1Params)
    manoeuvre: ManoeuvreParams = section(ManoeuvreParams)
    pure_pursuit: PurePursuitParams = section(PurePursuitParams)
