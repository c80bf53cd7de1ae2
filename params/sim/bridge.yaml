# SITL bridge: the emulated autopilot's stream rates, mission storage and protocol timing,
# and the lockstep clock. Every key: [range] unit; meaning. Schema: sitl_bridge/mavlink/config.py.
# Rates are per link (GCS and companion), changeable at run time by MAV_CMD_SET_MESSAGE_INTERVAL.
# Mission timing as the firmware does it (ArduPilot MissionItemProtocol.cpp, PX4
# mavlink_mission.h); capacities about a Cube's (ArduPilot: ~700 items in its storage).
# Outputs (ArduPilot flavour): which outputs the RoboClaws' RC inputs are wired to, their
# SERVOn_FUNCTION and SYSID_MYGCS at boot; the standard skid-steer rover here (73/74), which
# tools/sitl_mission.py rewires for --actuators autopilot-outputs (sitl_bridge/README.md).
telemetry:
  heartbeat_hz: 1.0  # [0, 50] Hz; HEARTBEAT (MAVLink: 1 Hz)
  sys_status_hz: 1.0  # [0, 50] Hz; SYS_STATUS
  system_time_hz: 1.0  # [0, 50] Hz; SYSTEM_TIME
  gps_raw_int_hz: 5.0  # [0, 50] Hz; GPS_RAW_INT (receiver rate)
  raw_imu_hz: 50.0  # [0, 400] Hz; RAW_IMU
  scaled_imu_hz: 0.0  # [0, 400] Hz; SCALED_IMU
  highres_imu_hz: 50.0  # [0, 400] Hz; HIGHRES_IMU
  attitude_hz: 10.0  # [0, 400] Hz; ATTITUDE
  sim_state_hz: 50.0  # [0, 400] Hz; SIM_STATE, the truth (a fresh sample every 50 Hz tick)
  global_position_int_hz: 10.0  # [0, 400] Hz; GLOBAL_POSITION_INT
  local_position_ned_hz: 10.0  # [0, 400] Hz; LOCAL_POSITION_NED
  vfr_hud_hz: 4.0  # [0, 50] Hz; VFR_HUD
  battery_status_hz: 1.0  # [0, 50] Hz; BATTERY_STATUS
  mission_current_hz: 1.0  # [0, 50] Hz; MISSION_CURRENT
  extended_sys_state_hz: 1.0  # [0, 50] Hz; EXTENDED_SYS_STATE
  servo_output_raw_hz: 2.0  # [0, 50] Hz; SERVO_OUTPUT_RAW
  home_position_hz: 0.5  # [0, 50] Hz; HOME_POSITION once home is set
  position_target_global_int_hz: 1.0  # [0, 50] Hz; POSITION_TARGET_GLOBAL_INT in GUIDED
mission:
  capacity: 700  # [1, 65535] items; mission items the autopilot stores
  fence_capacity: 84  # [1, 65535] items; fence items
  rally_capacity: 10  # [1, 65535] items; rally points
  ardupilot_retry_s: 1.0  # [0.05, 10] s; ArduPilot: repeat an item request
  ardupilot_timeout_s: 8.0  # [0.5, 60] s; ArduPilot: abandon an upload
  px4_retry_s: 0.25  # [0.05, 10] s; PX4: repeat an item request
  px4_timeout_s: 5.0  # [0.5, 60] s; PX4: abandon an upload
clock:
  control_rate_hz: 50.0  # [5, 400] Hz; lockstep tick rate (= companion)
  lockstep_timeout_s: 1.0  # [0.05, 60] s; wall time to wait for LS_DONE, then real-time pace
  lockstep_retry_s: 0.05  # [0.001, 10] s; wall time between copies of LS_TICK while LS_DONE is awaited (a lost one costs this)
  heartbeat_wall_period_s: 1.0  # [0.1, 10] s; HEARTBEAT period in wall time while lockstep waits
  start_unix_time_s: 1790000000.0  # [0, 4e+09] s; UNIX time at simulated t = 0 (SYSTEM_TIME)
outputs:
  left_output: 1  # [1, 16]; output wired to the left wheels' RC input
  right_output: 3  # [1, 16]; output wired to the right wheels' RC input
  left_function: 73  # [0, 200]; its SERVOn_FUNCTION at boot: 73 ThrottleLeft, 50 + n RCINn, 0 none
  right_function: 74  # [0, 200]; its SERVOn_FUNCTION at boot: 74 ThrottleRight, 50 + n RCINn, 0 none
  gcs_sysid: 255  # [1, 255]; SYSID_MYGCS at boot
