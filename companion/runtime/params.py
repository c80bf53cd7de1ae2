"""Tuning of the companion's own runtime (`params/tuning/companion.yaml`).

The link's stream rates, the mission semantics, the GCS parameter service, the run log and the
autopilot-outputs actuator backend. The loop rate and failsafes live in `runtime.yaml`.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, choice, flag, integer, number, section

__all__ = [
    "AutopilotOutputParams",
    "CompanionFailsafeParams",
    "CompanionParams",
    "DriveFaultParams",
    "GcsParams",
    "LinkParams",
    "MissionParams",
]


@dataclass(frozen=True)
class LinkParams:
    autopilot_sysid: int = integer(1, "", 1, 255, "system id of the autopilot (and the companion)")
    heartbeat_rate_hz: float = number(1.0, "Hz", 0.2, 10.0, "companion HEARTBEAT rate")
    position_rate_hz: float = number(50.0, "Hz", 1.0, 200.0, "GLOBAL_POSITION_INT stream rate")
    attitude_rate_hz: float = number(50.0, "Hz", 1.0, 200.0, "ATTITUDE stream rate")
    status_rate_hz: float = number(2.0, "Hz", 0.2, 20.0, "SYS_STATUS, MISSION_CURRENT rate")
    # The companion's filter fuses every fix: ask for GPS_RAW_INT at the receiver's rate
    # (u-blox M8/M9 on a Cube: 5 Hz, GPS_RATE_MS 200).
    gps_rate_hz: float = number(5.0, "Hz", 0.2, 20.0, "GPS_RAW_INT rate (the receiver's fix rate)")
    ack_timeout_s: float = number(1.0, "s", 0.05, 10.0, "wait for a COMMAND_ACK before re-sending")
    max_attempts: int = integer(3, "", 1, 10, "sends of a request before giving up on it")
    reconnect_interval_s: float = number(2.0, "s", 0.1, 60.0, "wait between reconnect attempts")


@dataclass(frozen=True)
class MissionParams:
    # ArduPilot Rover: WP_RADIUS 2 m. The companion's rover is slow and precise: 0.5 m.
    acceptance_radius_m: float = number(
        0.5, "m", 0.05, 50.0, "waypoint reached within this distance when the item gives none"
    )
    max_speed_mps: float = number(0.5, "m/s", 0.05, 5.0, "rover speed limit (ERC rule: 0.5 m/s)")
    cruise_speed_mps: float = number(0.5, "m/s", 0.05, 5.0, "mission speed until DO_CHANGE_SPEED")
    # The final point is reached when guidance stops on it (within its stop radius); with a
    # position estimate noisier than that radius it may never settle: then after this long
    # inside the acceptance radius it counts reached where the rover is, with a warning.
    final_stop_timeout_s: float = number(
        5.0, "s", 0.5, 600.0, "final point: reached after this long in its radius without a stop"
    )
    end_action: str = choice(
        "hold", ("hold", "hold_mode"), "at mission end: stop, or also switch the autopilot to HOLD"
    )
    # MISSION_ITEM_REACHED is sent once; the end of the mission is sent again until the
    # autopilot's MISSION_CURRENT says MISSION_STATE_COMPLETE (a lossy link may drop it).
    end_report_retry_s: float = number(
        1.0, "s", 0.1, 60.0, "mission end: re-send the final MISSION_ITEM_REACHED this often"
    )
    end_report_attempts: int = integer(
        5, "", 1, 100, "mission end: reports sent until the autopilot says the mission is complete"
    )
    item_timeout_s: float = number(1.5, "s", 0.1, 10.0, "mission download: wait per item")
    max_attempts: int = integer(5, "", 1, 20, "mission download: requests of one item")
    verify_interval_s: float = number(
        10.0, "s", 0.0, 600.0, "re-download in AUTO to catch changed missions (0: never)"
    )

    def __post_init__(self) -> None:
        if self.cruise_speed_mps > self.max_speed_mps:
            raise ParamError(
                f"cruise_speed_mps {self.cruise_speed_mps} above max_speed_mps {self.max_speed_mps}"
            )


@dataclass(frozen=True)
class GcsParams:
    signal_rate_hz: float = number(
        5.0, "Hz", 0.0, 50.0, "NAMED_VALUE_FLOAT/DEBUG_VECT rate of the key signals (0: off)"
    )
    param_burst: int = integer(20, "", 1, 500, "PARAM_VALUE messages sent per tick for a list")
    health_interval_s: float = number(
        1.0, "s", 0.1, 60.0, "motor drives' battery and error flags read this often"
    )


@dataclass(frozen=True)
class AutopilotOutputParams:
    # ArduPilot: SERVOn numbers of the outputs wired to the RoboClaws' RC inputs. For rc_override
    # their SERVOn_FUNCTION is RCINn (50 + n), for do_set_servo 0 (deploy/README.md).
    left_servo: int = integer(1, "", 1, 16, "ArduPilot output carrying left throttle")
    right_servo: int = integer(3, "", 1, 16, "ArduPilot output carrying right throttle")
    method: str = choice(
        "rc_override", ("rc_override", "do_set_servo"), "ArduPilot: RC override or DO_SET_SERVO"
    )
    pwm_neutral_us: float = number(1500.0, "us", 800.0, 2200.0, "PWM for zero throttle")
    pwm_span_us: float = number(500.0, "us", 10.0, 1000.0, "PWM offset for full throttle")
    # PX4: actuator numbers (1..6) of DO_SET_ACTUATOR mapped to the motors by the PX4 params.
    left_actuator: int = integer(1, "", 1, 6, "PX4 DO_SET_ACTUATOR index of left throttle")
    right_actuator: int = integer(2, "", 1, 6, "PX4 DO_SET_ACTUATOR index of right throttle")
    reverse_left: bool = flag(False, "invert the left throttle")
    reverse_right: bool = flag(False, "invert the right throttle")

    def __post_init__(self) -> None:
        if self.left_servo == self.right_servo or self.left_actuator == self.right_actuator:
            raise ParamError("left and right throttle need different outputs")


@dataclass(frozen=True)
class CompanionFailsafeParams:
    # ArduPilot Rover's failsafe leaves the vehicle in HOLD when the link returns, so a person
    # decides when it moves again: the default. True: the mode in force carries on at once.
    resume_on_recovery: bool = flag(
        False, "autopilot link back after a failsafe: resume (true) or stay stopped until a mode"
    )


@dataclass(frozen=True)
class DriveFaultParams:
    # companion.runtime.drive_fault: the fault stops every motor; it clears on a disarm, or
    # after clear_after_s of healthy drives while armed when that is above 0.
    max_failing_ticks: int = integer(
        10, "", 1, 500, "consecutive ticks of failed motor commands before the drive fault"
    )
    clear_after_s: float = number(
        0.0, "s", 0.0, 600.0, "drive fault clears after this long healthy (0: only on disarm)"
    )


@dataclass(frozen=True)
class CompanionParams:
    link: LinkParams = section(LinkParams)
    mission: MissionParams = section(MissionParams)
    gcs: GcsParams = section(GcsParams)
    autopilot_outputs: AutopilotOutputParams = section(AutopilotOutputParams)
    failsafe: CompanionFailsafeParams = section(CompanionFailsafeParams)
    drive_fault: DriveFaultParams = section(DriveFaultParams)
