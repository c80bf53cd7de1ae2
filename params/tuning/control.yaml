# Motion control tuning: speed and yaw-rate PIDs per manoeuvre, PWM, mixer, limits (SPEC §6).
# Every key: [range] unit; meaning. Degrees here become radians once, at load.
#
# PWM is RC-style (1500 us neutral, +-500 us full scale); full throttle asks 20 N m of every
# wheel (the motors give 45 N m at the RoboClaw current limit), so 1 us of throttle is 1.6 N
# of thrust and 1 us of steering 0.56 N m of yaw moment. The Coulomb feed-forwards come from
# the ground model: rolling resistance 0.06 x 490 N = 29 N -> 18 us; lateral sliding on a
# turn 0.45 x sum(N_i |x_i|) = 63 N m -> 113 us, plus the rolling moment on a pivot -> 131 us.
# The yaw-rate Coulomb feed-forward acts in ROTATE only. A pivot slides every wheel sideways
# and needs its break-away moment at once; a rolling rover's lateral force grows with the slip
# (viscous-like near zero yaw rate), so a switched 113 us across +-3 deg/s made the straight a
# relay limit cycle (+-6 deg/s at 2.5 s, L1 commands amplified three times). Rolling, the yaw
# loop has a proportional feed-forward instead (as ArduPilot's ATC_STR_RAT_FF), below the
# PyBullet rover's 160 us per rad/s so it never over-steers on its own. MOVE's yaw ki is below
# the pivot's: the rolling turn-in lags its falling yaw-rate command, and at 1000 us/rad the
# integral that gathered there (+20 us) swung the rover past the line, so the straight's yaw
# rate still hunted 1.1-1.4 deg/s five seconds on (0.8 at 600, 0.6 at 500); lower still costs
# the planar 20 m square's cross-track RMS (0.035 m at 1000, 0.043 at 600, 0.046 at 500).
# Speed: the setpoint ramps up at accel (ArduPilot ATC_ACCEL_MAX) but never more than
# speed_lead ahead of the measured speed, the speed integrator is held while the rover speeds up
# behind that held ramp, ROTATE's speed integral (the pivot's drift) is not carried into the
# drive, and the loop's output is limited to what the mixer leaves beside the steering: the
# turn-in after a pivot, which takes most of the thrust, wound the integrator up and the rover
# overshot to 0.64 m/s (0.51 now). MOVE's speed ki is low because rolling needs only the
# rolling-resistance feed-forward; its kp 400 brakes the end of the turn-in's approach.
# Gains per manoeuvre (gain scheduling): ROTATE and STOP brake harder (speed kp), APPROACH adds
# a little yaw-rate D to damp the swing as L1 shrinks onto the final point (thesis §4.1).
# stopped_speed must exceed guidance approach_min_speed so STOP lets go on arrival.
speed:
  integrator_limit_us: 250.0  # [0, 500] us; integral term clamp
  ff_static_band_mps: 0.05  # [0.001, 1] m/s; speed over which F_s builds up
  d_cutoff_hz: 5.0  # [0, 200] Hz; derivative low-pass (0 = none)
  slew_us_per_s: 2500.0  # [0, 1e+06] us/s; throttle slew limit (0 = none)
  rotate:
    kp_us_per_mps: 600.0  # [0, 100000] us/(m/s); proportional
    ki_us_per_m: 300.0  # [0, 100000] us/m; integral (per m/s of error per s)
    kd_us_s2_per_m: 0.0  # [0, 10000] us s^2/m; derivative on measured speed
    ff_us_per_mps: 5.0  # [0, 10000] us/(m/s); feed-forward on the setpoint
    ff_static_us: 18.0  # [0, 500] us; Coulomb feed-forward (rolling resistance)
  move:
    kp_us_per_mps: 400.0  # [0, 100000] us/(m/s); proportional
    ki_us_per_m: 100.0  # [0, 100000] us/m; integral (per m/s of error per s)
    kd_us_s2_per_m: 0.0  # [0, 10000] us s^2/m; derivative on measured speed
    ff_us_per_mps: 5.0  # [0, 10000] us/(m/s); feed-forward on the setpoint
    ff_static_us: 18.0  # [0, 500] us; Coulomb feed-forward (rolling resistance)
  approach:
    kp_us_per_mps: 300.0  # [0, 100000] us/(m/s); proportional
    ki_us_per_m: 300.0  # [0, 100000] us/m; integral (per m/s of error per s)
    kd_us_s2_per_m: 0.0  # [0, 10000] us s^2/m; derivative on measured speed
    ff_us_per_mps: 5.0  # [0, 10000] us/(m/s); feed-forward on the setpoint
    ff_static_us: 18.0  # [0, 500] us; Coulomb feed-forward (rolling resistance)
  stop:
    kp_us_per_mps: 600.0  # [0, 100000] us/(m/s); proportional
    ki_us_per_m: 300.0  # [0, 100000] us/m; integral (per m/s of error per s)
    kd_us_s2_per_m: 0.0  # [0, 10000] us s^2/m; derivative on measured speed
    ff_us_per_mps: 5.0  # [0, 10000] us/(m/s); feed-forward on the setpoint
    ff_static_us: 18.0  # [0, 500] us; Coulomb feed-forward (rolling resistance)
yaw_rate:
  integrator_limit_us: 300.0  # [0, 500] us; integral term clamp
  ff_static_band_degps: 3.0  # [0.05, 60] deg/s; yaw rate over which F_s builds up
  d_cutoff_hz: 5.0  # [0, 200] Hz; derivative low-pass (0 = none)
  slew_us_per_s: 3000.0  # [0, 1e+06] us/s; steering slew limit (0 = none)
  rotate:
    kp_us_per_radps: 300.0  # [0, 100000] us/(rad/s); proportional
    ki_us_per_rad: 1000.0  # [0, 100000] us/rad; integral (per rad/s of error per s)
    kd_us_s2_per_rad: 0.0  # [0, 10000] us s^2/rad; derivative on measured rate
    ff_us_per_radps: 0.0  # [0, 10000] us/(rad/s); feed-forward on the setpoint
    ff_static_us: 131.0  # [0, 500] us; Coulomb feed-forward (lateral sliding)
  move:
    kp_us_per_radps: 300.0  # [0, 100000] us/(rad/s); proportional
    ki_us_per_rad: 600.0  # [0, 100000] us/rad; integral (per rad/s of error per s)
    kd_us_s2_per_rad: 0.0  # [0, 10000] us s^2/rad; derivative on measured rate
    ff_us_per_radps: 100.0  # [0, 10000] us/(rad/s); feed-forward on the setpoint
    ff_static_us: 0.0  # [0, 500] us; Coulomb feed-forward (lateral sliding)
  approach:
    kp_us_per_radps: 300.0  # [0, 100000] us/(rad/s); proportional
    ki_us_per_rad: 1000.0  # [0, 100000] us/rad; integral (per rad/s of error per s)
    kd_us_s2_per_rad: 5.0  # [0, 10000] us s^2/rad; derivative on measured rate
    ff_us_per_radps: 100.0  # [0, 10000] us/(rad/s); feed-forward on the setpoint
    ff_static_us: 0.0  # [0, 500] us; Coulomb feed-forward (lateral sliding)
  stop:
    kp_us_per_radps: 300.0  # [0, 100000] us/(rad/s); proportional
    ki_us_per_rad: 1000.0  # [0, 100000] us/rad; integral (per rad/s of error per s)
    kd_us_s2_per_rad: 0.0  # [0, 10000] us s^2/rad; derivative on measured rate
    ff_us_per_radps: 0.0  # [0, 10000] us/(rad/s); feed-forward on the setpoint
    ff_static_us: 0.0  # [0, 500] us; Coulomb feed-forward (lateral sliding)
mixer:
  neutral_pwm_us: 1500.0  # [1000, 2000] us; RC neutral
  half_range_pwm_us: 500.0  # [100, 1000] us; neutral to full scale
  full_scale_wheel_torque_nm: 20.0  # [0.1, 500] N m; torque per wheel at full throttle (must not exceed the motor)
  steering_priority: 1.0  # [0, 1]; on saturation: 0 throttle wins, 0.5 even scaling, 1 steering wins
limits:
  max_speed_mps: 0.5  # [0.01, 2] m/s; commanded speed clamp (competition)
  accel_mps2: 0.5  # [0, 10] m/s^2; speed setpoint ramp while speeding up (0 = none)
  decel_mps2: 0.0  # [0, 10] m/s^2; speed setpoint ramp while slowing down (0 = none)
  speed_lead_mps: 0.1  # [0.01, 2] m/s; largest lead of the ramped speed setpoint over the measured speed
  max_yaw_rate_degps: 90.0  # [1, 360] deg/s; commanded yaw rate clamp
  max_side_speed_mps: 0.7  # [0.05, 5] m/s; largest wheel ground speed a command may ask for
  icr_x_m: 0.0  # [-1, 1] m; commanded x_ICR from the CoM (Caracciolo)
  icr_margin_m: 0.05  # [0, 1] m; x_ICR kept this far inside the axles
  stopped_speed_mps: 0.06  # [0, 0.5] m/s; in STOP, below this wheel speed the loops reset and release
