"""Telemetry: the messages the autopilot streams, built from the simulation (schedule: streams.py).

Every time field is simulated time: `time_boot_ms`/`time_usec` count from the bridge's t = 0,
SYSTEM_TIME's UNIX time is `start_unix_time_s` + t. Units and frames as MAVLink defines each
field (degE7, mm, cm/s, cdeg, mG, mrad/s); the conversions are `companion.wire_units`.
The state they report is a `Snapshot` (snapshot.py, its types re-exported here).
The autopilot's own estimate (GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE) is the plant's
truth, as a well-tuned EKF would give it, but for its yaw (ATTITUDE, ATTITUDE_QUATERNION, the
headings), which carries a compass-class error (`Snapshot.ahrs_yaw_rad`, sensors/heading.py);
the raw sensor messages (RAW_IMU, HIGHRES_IMU, GPS_RAW_INT) carry the sensor models' samples
with their noise. SIM_STATE carries the truth
itself, as ArduPilot's SITL sends it, for a companion that judges its control alone.

Positions are about the fixed NED origin of the simulation (the EKF origin, where the plant's
NED frame is anchored), never about home: a GCS may move home (MAV_CMD_DO_SET_HOME) at any
time, and the rover does not move with it. Angles go out as MAVLink states them: yaw in
(-π, π] in ATTITUDE and SIM_STATE, heading in [0, 360)° in GLOBAL_POSITION_INT.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from companion import wire_units as wu
from companion.frames import ned_from_geodetic, quaternion_from_euler
from sitl_bridge.mavlink.snapshot import (  # the state types, re-exported in __all__
    BatteryState,
    GpsLike,
    ImuLike,
    Snapshot,
    Status,
)

__all__ = [
    "BatteryState",
    "GpsLike",
    "ImuLike",
    "Snapshot",
    "Status",
    "build",
    "streamable",
]


def _ms(t_s: float) -> int:
    return round(t_s * 1000.0) & 0xFFFFFFFF


def _heartbeat(s: Snapshot) -> mav.MAVLink_message:
    st = s.status
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_GROUND_ROVER,
        st.mav_autopilot,
        st.base_mode,
        st.custom_mode,
        st.system_status,
        3,
    )


_SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_GPS
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mav.MAV_SYS_STATUS_AHRS
    | mav.MAV_SYS_STATUS_SENSOR_BATTERY
)


def _sys_status(s: Snapshot) -> mav.MAVLink_message:
    health = _SENSORS if s.gps.fix_type >= 3 else _SENSORS & ~mav.MAV_SYS_STATUS_SENSOR_GPS
    b = s.battery
    return mav.MAVLink_sys_status_message(
        _SENSORS,
        _SENSORS,
        health,
        0,
        min(65535, round(b.voltage_v * 1000.0)),
        round(b.current_a * 100.0),
        round(b.remaining_frac * 100.0),
        0,
        0,
        0,
        0,
        0,
        0,
    )


def _system_time(s: Snapshot) -> mav.MAVLink_message:
    return mav.MAVLink_system_time_message(wu.us_from_s(s.unix_time_s), _ms(s.t_s))


def _gps_raw_int(s: Snapshot) -> mav.MAVLink_message:
    g = s.gps
    vn, ve, _ = g.vel_ned_mps
    ground_mps = math.hypot(vn, ve)
    cog = wu.cdeg_from_rad(math.atan2(ve, vn)) % 36000 if ground_mps > 0.05 else 65535
    return mav.MAVLink_gps_raw_int_message(
        wu.us_from_s(g.t_s),
        g.fix_type,
        wu.degE7_from_deg(g.lat_deg),
        wu.degE7_from_deg(g.lon_deg),
        wu.mm_from_m(g.alt_m),
        min(65535, round(g.hdop * 100.0)),
        65535,
        min(65535, round(ground_mps * 100.0)),
        cog,
        g.satellites,
        wu.mm_from_m(g.alt_m),
        round(g.h_acc_m * 1000.0),
        round(2.0 * g.h_acc_m * 1000.0),
        round(g.vel_acc_mps * 1000.0),
        0,
        0,
    )


def _raw_imu(s: Snapshot) -> mav.MAVLink_message:
    a, w = s.imu.accel_frd_mps2, s.imu.gyro_frd_radps
    return mav.MAVLink_raw_imu_message(
        wu.us_from_s(s.imu.t_s),
        *(wu.mg_from_mps2(v) for v in a),
        *(wu.mrad_from_rad(v) for v in w),
        0,
        0,
        0,
        0,
        0,
    )


def _scaled_imu(s: Snapshot) -> mav.MAVLink_message:
    a, w = s.imu.accel_frd_mps2, s.imu.gyro_frd_radps
    return mav.MAVLink_scaled_imu_message(
        _ms(s.imu.t_s),
        *(wu.mg_from_mps2(v) for v in a),
        *(wu.mrad_from_rad(v) for v in w),
        0,
        0,
        0,
        0,
    )


def _highres_imu(s: Snapshot) -> mav.MAVLink_message:
    a, w = s.imu.accel_frd_mps2, s.imu.gyro_frd_radps
    # fields_updated: bits 0-5 = accelerometer and gyro axes.
    return mav.MAVLink_highres_imu_message(
        wu.us_from_s(s.imu.t_s), *a, *w, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0x3F, 0
    )


def _attitude(s: Snapshot) -> mav.MAVLink_message:
    e, w = s.ahrs_euler, s.truth.omega_frd_radps
    return mav.MAVLink_attitude_message(_ms(s.t_s), e.roll_rad, e.pitch_rad, e.yaw_rad, *w)


def _sim_state(s: Snapshot) -> mav.MAVLink_message:
    """The simulator's truth (ArduPilot SITL's SIM_STATE): attitude, body rates, specific
    force (what an ideal accelerometer reads, FRD), position and NED velocity."""
    t, e = s.truth, s.euler
    q = quaternion_from_euler(e)
    p = s.position
    return mav.MAVLink_sim_state_message(
        q.w,
        q.x,
        q.y,
        q.z,
        e.roll_rad,
        e.pitch_rad,
        e.yaw_rad,
        *t.specific_force_frd_mps2,
        *t.omega_frd_radps,
        p.lat_deg,
        p.lon_deg,
        p.alt_m,
        0.0,  # std_dev_horz, std_dev_vert: the truth has none
        0.0,
        *t.vel_ned_mps,
        wu.degE7_from_deg(p.lat_deg),
        wu.degE7_from_deg(p.lon_deg),
    )


def _global_position_int(s: Snapshot) -> mav.MAVLink_message:
    p = s.position
    vn, ve, vd = s.truth.vel_ned_mps
    hdg = wu.cdeg_from_rad(s.ahrs_euler.yaw_rad) % 36000
    return mav.MAVLink_global_position_int_message(
        _ms(s.t_s),
        wu.degE7_from_deg(p.lat_deg),
        wu.degE7_from_deg(p.lon_deg),
        wu.mm_from_m(p.alt_m),
        wu.mm_from_m(-s.truth.pos_ned_m[2]),
        wu.cmps_from_mps(vn),
        wu.cmps_from_mps(ve),
        wu.cmps_from_mps(vd),
        hdg,
    )


def _local_position_ned(s: Snapshot) -> mav.MAVLink_message:
    return mav.MAVLink_local_position_ned_message(
        _ms(s.t_s), *s.truth.pos_ned_m, *s.truth.vel_ned_mps
    )


def _vfr_hud(s: Snapshot) -> mav.MAVLink_message:
    vn, ve, vd = s.truth.vel_ned_mps
    speed = math.hypot(vn, ve)
    hdg = round(math.degrees(s.ahrs_euler.yaw_rad)) % 360
    throttle = max(abs(p - 1500) for p in s.status.servo_pwm_us[:4]) // 5
    alt = s.position.alt_m
    return mav.MAVLink_vfr_hud_message(speed, speed, hdg, min(100, throttle), alt, -vd)


def _battery_status(s: Snapshot) -> mav.MAVLink_message:
    b = s.battery
    cells = [65535] * 10
    cells[0] = min(65534, round(b.voltage_v * 1000.0))  # the whole pack as one "cell" (spec)
    return mav.MAVLink_battery_status_message(
        0,
        mav.MAV_BATTERY_FUNCTION_ALL,
        mav.MAV_BATTERY_TYPE_LIPO,
        32767,
        cells,
        round(b.current_a * 100.0),
        round(b.consumed_ah * 1000.0),
        -1,
        round(b.remaining_frac * 100.0),
        0,
        mav.MAV_BATTERY_CHARGE_STATE_OK,
        [0, 0, 0, 0],
        0,
        0,
    )


def _mission_current(s: Snapshot) -> mav.MAVLink_message:
    st = s.status
    if st.mission_total == 0:
        state = mav.MISSION_STATE_NO_MISSION
    elif st.mission_complete:
        state = mav.MISSION_STATE_COMPLETE
    else:
        state = mav.MISSION_STATE_ACTIVE if st.mission_running else mav.MISSION_STATE_PAUSED
    return mav.MAVLink_mission_current_message(st.mission_seq, st.mission_total, state, 0)


def _extended_sys_state(s: Snapshot) -> mav.MAVLink_message:
    # A rover is always on the ground, armed or not (landed_state is for aircraft).
    return mav.MAVLink_extended_sys_state_message(
        mav.MAV_VTOL_STATE_UNDEFINED, mav.MAV_LANDED_STATE_ON_GROUND
    )


def _servo_output_raw(s: Snapshot) -> mav.MAVLink_message:
    return mav.MAVLink_servo_output_raw_message(
        wu.us_from_s(s.t_s) & 0xFFFFFFFF, 0, *s.status.servo_pwm_us
    )


def _home_position(s: Snapshot) -> mav.MAVLink_message:
    h = s.home
    n, e, d = ned_from_geodetic(h, s.origin)  # x, y, z: home in the local frame (MAVLink)
    return mav.MAVLink_home_position_message(
        wu.degE7_from_deg(h.lat_deg),
        wu.degE7_from_deg(h.lon_deg),
        wu.mm_from_m(h.alt_m),
        n,
        e,
        d,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        wu.us_from_s(s.t_s),
    )


def _position_target_global_int(s: Snapshot) -> mav.MAVLink_message | None:
    target = s.status.guided_target
    if target is None:
        return None
    ignore_all_but_position = 0b0000_1111_1111_1000  # POSITION_TARGET_TYPEMASK: use x, y, z
    return mav.MAVLink_position_target_global_int_message(
        _ms(s.t_s),
        mav.MAV_FRAME_GLOBAL_INT,
        ignore_all_but_position,
        wu.degE7_from_deg(target.lat_deg),
        wu.degE7_from_deg(target.lon_deg),
        target.alt_m,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    )


def attitude_quaternion(s: Snapshot) -> mav.MAVLink_message:
    q = quaternion_from_euler(s.ahrs_euler)
    w = s.truth.omega_frd_radps
    return mav.MAVLink_attitude_quaternion_message(
        _ms(s.t_s), q.w, q.x, q.y, q.z, *w, [0.0, 0.0, 0.0, 0.0]
    )


_BUILDERS: dict[str, Callable[[Snapshot], mav.MAVLink_message | None]] = {
    "HEARTBEAT": _heartbeat,
    "SYS_STATUS": _sys_status,
    "SYSTEM_TIME": _system_time,
    "GPS_RAW_INT": _gps_raw_int,
    "RAW_IMU": _raw_imu,
    "SCALED_IMU": _scaled_imu,
    "HIGHRES_IMU": _highres_imu,
    "ATTITUDE": _attitude,
    "SIM_STATE": _sim_state,
    "ATTITUDE_QUATERNION": attitude_quaternion,
    "GLOBAL_POSITION_INT": _global_position_int,
    "LOCAL_POSITION_NED": _local_position_ned,
    "VFR_HUD": _vfr_hud,
    "BATTERY_STATUS": _battery_status,
    "MISSION_CURRENT": _mission_current,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "SERVO_OUTPUT_RAW": _servo_output_raw,
    "HOME_POSITION": _home_position,
    "POSITION_TARGET_GLOBAL_INT": _position_target_global_int,
}


def streamable() -> frozenset[str]:
    return frozenset(_BUILDERS)


def build(name: str, snapshot: Snapshot) -> mav.MAVLink_message | None:
    """The message `name` now, or None when it has nothing to say (no GUIDED target)."""
    return _BUILDERS[name](snapshot)
