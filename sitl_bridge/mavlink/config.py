"""Settings of the bridge's autopilot emulation and clock (`params/sim/bridge.yaml`)."""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import ParamError, integer, number, section

__all__ = [
    "ArduPilotOutputParams",
    "BridgeParams",
    "ClockParams",
    "MissionParams",
    "TelemetryRates",
]


@dataclass(frozen=True)
class TelemetryRates:
    """Default stream rates (Hz, 0 = off) on each link, as the firmware streams them."""

    heartbeat_hz: float = number(1.0, "Hz", 0.0, 50.0, "HEARTBEAT (MAVLink: 1 Hz)")
    sys_status_hz: float = number(1.0, "Hz", 0.0, 50.0, "SYS_STATUS")
    system_time_hz: float = number(1.0, "Hz", 0.0, 50.0, "SYSTEM_TIME")
    gps_raw_int_hz: float = number(5.0, "Hz", 0.0, 50.0, "GPS_RAW_INT (receiver rate)")
    raw_imu_hz: float = number(50.0, "Hz", 0.0, 400.0, "RAW_IMU")
    scaled_imu_hz: float = number(0.0, "Hz", 0.0, 400.0, "SCALED_IMU")
    highres_imu_hz: float = number(50.0, "Hz", 0.0, 400.0, "HIGHRES_IMU")
    attitude_hz: float = number(10.0, "Hz", 0.0, 400.0, "ATTITUDE")
    sim_state_hz: float = number(
        50.0, "Hz", 0.0, 400.0, "SIM_STATE, the truth (a fresh sample every 50 Hz tick)"
    )
    global_position_int_hz: float = number(10.0, "Hz", 0.0, 400.0, "GLOBAL_POSITION_INT")
    local_position_ned_hz: float = number(10.0, "Hz", 0.0, 400.0, "LOCAL_POSITION_NED")
    vfr_hud_hz: float = number(4.0, "Hz", 0.0, 50.0, "VFR_HUD")
    battery_status_hz: float = number(1.0, "Hz", 0.0, 50.0, "BATTERY_STATUS")
    mission_current_hz: float = number(1.0, "Hz", 0.0, 50.0, "MISSION_CURRENT")
    extended_sys_state_hz: float = number(1.0, "Hz", 0.0, 50.0, "EXTENDED_SYS_STATE")
    servo_output_raw_hz: float = number(2.0, "Hz", 0.0, 50.0, "SERVO_OUTPUT_RAW")
    home_position_hz: float = number(0.5, "Hz", 0.0, 50.0, "HOME_POSITION once home is set")
    position_target_global_int_hz: float = number(
        1.0, "Hz", 0.0, 50.0, "POSITION_TARGET_GLOBAL_INT in GUIDED"
    )


@dataclass(frozen=True)
class MissionParams:
    capacity: int = integer(700, "items", 1, 65535, "mission items the autopilot stores")
    fence_capacity: int = integer(84, "items", 1, 65535, "fence items")
    rally_capacity: int = integer(10, "items", 1, 65535, "rally points")
    # MissionItemProtocol.cpp (ArduPilot) and mavlink_mission.h (PX4).
    ardupilot_retry_s: float = number(1.0, "s", 0.05, 10.0, "ArduPilot: repeat an item request")
    ardupilot_timeout_s: float = number(8.0, "s", 0.5, 60.0, "ArduPilot: abandon an upload")
    px4_retry_s: float = number(0.25, "s", 0.05, 10.0, "PX4: repeat an item request")
    px4_timeout_s: float = number(5.0, "s", 0.5, 60.0, "PX4: abandon an upload")


@dataclass(frozen=True)
class ClockParams:
    control_rate_hz: float = number(50.0, "Hz", 5.0, 400.0, "lockstep tick rate (= companion)")
    lockstep_timeout_s: float = number(
        1.0, "s", 0.05, 60.0, "wall time to wait for LS_DONE, then real-time pace"
    )
    # A few companion ticks long (a tick takes 3-10 ms), so a companion that is merely busy is
    # rarely asked twice, and a lost message costs 50 ms instead of the 1 s timeout. (ArduPilot's
    # JSON SITL likewise re-sends an unanswered frame with the same frame_count, which the
    # physics side uses to tell a duplicate from a new step.)
    lockstep_retry_s: float = number(
        0.05,
        "s",
        0.001,
        10.0,
        "wall time between copies of LS_TICK while LS_DONE is awaited (a lost one costs this)",
    )
    heartbeat_wall_period_s: float = number(
        1.0, "s", 0.1, 10.0, "HEARTBEAT period in wall time while lockstep waits"
    )
    start_unix_time_s: float = number(
        1.79e9, "s", 0.0, 4.0e9, "UNIX time at simulated t = 0 (SYSTEM_TIME)"
    )


@dataclass(frozen=True)
class ArduPilotOutputParams:
    """The ArduPilot flavour's wheel outputs: which outputs the RoboClaws' RC inputs are wired
    to (autopilot-outputs backend), their SERVOn_FUNCTION at boot, and SYSID_MYGCS at boot
    (ArduPilot takes RC_CHANNELS_OVERRIDE only from that system). The defaults are the standard
    skid-steer rover: ThrottleLeft on output 1, ThrottleRight on output 3."""

    left_output: int = integer(1, "", 1, 16, "output wired to the left wheels' RC input")
    right_output: int = integer(3, "", 1, 16, "output wired to the right wheels' RC input")
    left_function: int = integer(
        73, "", 0, 200, "its SERVOn_FUNCTION at boot: 73 ThrottleLeft, 50 + n RCINn, 0 none"
    )
    right_function: int = integer(
        74, "", 0, 200, "its SERVOn_FUNCTION at boot: 74 ThrottleRight, 50 + n RCINn, 0 none"
    )
    gcs_sysid: int = integer(255, "", 1, 255, "SYSID_MYGCS at boot")

    def __post_init__(self) -> None:
        if self.left_output == self.right_output:
            raise ParamError("outputs.left_output and right_output must differ")


@dataclass(frozen=True)
class BridgeParams:
    telemetry: TelemetryRates = section(TelemetryRates)
    mission: MissionParams = section(MissionParams)
    clock: ClockParams = section(ClockParams)
    outputs: ArduPilotOutputParams = section(ArduPilotOutputParams)

    def __post_init__(self) -> None:
        if self.telemetry.heartbeat_hz <= 0.0:
            raise ParamError("telemetry.heartbeat_hz must be positive: clients need heartbeats")
