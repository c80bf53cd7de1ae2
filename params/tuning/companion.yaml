# Companion runtime: autopilot link, missions, GCS service, autopilot-outputs backend. [range] unit; meaning.
link:
  autopilot_sysid: 1  # [1, 255]; system id of the autopilot (and the companion)
  heartbeat_rate_hz: 1.0  # [0.2, 10] Hz; companion HEARTBEAT rate
  position_rate_hz: 50.0  # [1, 200] Hz; GLOBAL_POSITION_INT stream rate
  attitude_rate_hz: 50.0  # [1, 200] Hz; ATTITUDE stream rate
  status_rate_hz: 2.0  # [0.2, 20] Hz; SYS_STATUS, MISSION_CURRENT rate
  gps_rate_hz: 5.0  # [0.2, 20] Hz; GPS_RAW_INT rate (the receiver's fix rate)
  ack_timeout_s: 1.0  # [0.05, 10] s; wait for a COMMAND_ACK before re-sending
  max_attempts: 3  # [1, 10]; sends of a request before giving up on it
  reconnect_interval_s: 2.0  # [0.1, 60] s; wait between reconnect attempts
mission:
  acceptance_radius_m: 0.5  # [0.05, 50] m; waypoint reached within this distance when the item gives none
  max_speed_mps: 0.5  # [0.05, 5] m/s; rover speed limit (ERC rule: 0.5 m/s)
  cruise_speed_mps: 0.5  # [0.05, 5] m/s; mission speed until DO_CHANGE_SPEED
  final_stop_timeout_s: 5.0  # [0.5, 600] s; final point: reached after this long in its radius without a stop
  end_action: hold  # one of hold, hold_mode; at mission end: stop, or also switch the autopilot to HOLD
  end_report_retry_s: 1.0  # [0.1, 60] s; mission end: re-send the final MISSION_ITEM_REACHED this often
  end_report_attempts: 5  # [1, 100]; mission end: reports sent until the autopilot says the mission is complete
  item_timeout_s: 1.5  # [0.1, 10] s; mission download: wait per item
  max_attempts: 5  # [1, 20]; mission download: requests of one item
  verify_interval_s: 10.0  # [0, 600] s; re-download in AUTO to catch changed missions (0: never)
gcs:
  signal_rate_hz: 5.0  # [0, 50] Hz; NAMED_VALUE_FLOAT/DEBUG_VECT rate of the key signals (0: off)
  param_burst: 20  # [1, 500]; PARAM_VALUE messages sent per tick for a list
  health_interval_s: 1.0  # [0.1, 60] s; motor drives' battery and error flags read this often
autopilot_outputs:
  left_servo: 1  # [1, 16]; ArduPilot output carrying left throttle
  right_servo: 3  # [1, 16]; ArduPilot output carrying right throttle
  method: rc_override  # one of rc_override, do_set_servo; ArduPilot: RC override or DO_SET_SERVO
  pwm_neutral_us: 1500.0  # [800, 2200] us; PWM for zero throttle
  pwm_span_us: 500.0  # [10, 1000] us; PWM offset for full throttle
  left_actuator: 1  # [1, 6]; PX4 DO_SET_ACTUATOR index of left throttle
  right_actuator: 2  # [1, 6]; PX4 DO_SET_ACTUATOR index of right throttle
  reverse_left: false  # true or false; invert the left throttle
  reverse_right: false  # true or false; invert the right throttle
failsafe:
  resume_on_recovery: false  # true or false; autopilot link back after a failsafe: resume (true) or stay stopped until a mode
drive_fault:
  max_failing_ticks: 10  # [1, 500]; consecutive ticks of failed motor commands before the drive fault
  clear_after_s: 0.0  # [0, 600] s; drive fault clears after this long healthy (0: only on disarm)
