# Navigation filter tuning (companion/estimation). Every key: [range] unit; meaning.
# Schema: companion/estimation/params.py. Process noises are spectral densities, so the tuning
# holds at any IMU rate. Gates in σ, as ArduPilot's EK3_*_I_GATE (500 = 5σ); the glitch logic
# follows EK3_GLITCH_RAD (25 m) and EKF3's no-airspeed retry time (7 s). The GPS drift
# (bias_sigma_m, bias_time_constant_s) describes the receiver and should match it; the delay
# is the receiver's fix age on arrival (EK3_GPS_DELAY 220 ms; u-blox M8 at 5 Hz about 0.2 s).
# The sideways slide is small driving straight and grows with the yaw rate (measured on the
# PyBullet chassis: 1.5 cm over 20 s straight). The autopilot's yaw is fused with its slow error
# as a state (heading.noise_deg, bias_time_constant_s), every heading.interval_s.
# A turn's scrub error of the odometry holds for the whole turn, yet it is fused at every tick
# as if white: turn_noise_gain 1.0 (not the 0.2 a single sample's spread suggests) keeps 50
# samples a second from outvoting the GPS velocity (PyBullet: the wheels' mean read 0.09 m/s
# for 0.14 m/s in the final turn of the thesis scenario, 0.1 m of the error at the goal).
# The controllers steer by the filter's position and yaw with their corrections fed in over
# output.time_constant_s (EKF3's output predictor, EK3_TAU_OUTPUT; 0.1-0.5 s there, for aircraft):
# at 0.5 m/s a 5 Hz fix steps the position by 1-2 cm, as far as the rover moves between fixes
# on its final approach, so the lag is longer here. PyBullet thesis run, seeds 1-3: at 0 s
# (the filter's state) the rover pivoted on the goal chasing the estimate on two seeds, 41.4-44.8 s,
# max roll 0.92-1.76 deg; at 0.5 s still on two; at 3 s (and the calibrated odometry scale) on
# none: 40.4-41.8 s, max roll 0.43-0.49 deg.
# Since then the final approach holds its heading within steer_freeze_radius, so the pivot on
# the goal is gone at any lag; the lag still costs at the stop (the rover stops where the
# output says the goal is): seeds 1-10, the output 0.27 m RMS from the truth at the stop, the
# filter 0.23 m. Yet 1 s (seeds 1-9, compass on) ended 0.265 m RMS from the goal against 0.264
# m at 3 s, with max roll 0.51-0.66 deg on 4 seeds; a lag shortened below 0.3 m/s (braking
# into the stop) closed only after the stop (the braking lasts under 1 s) and rocked the
# chassis after the pivot (roll 0.68 deg); the corrections along the heading (where the rover
# stops) passed at 0.5 s, across it at 3 s, left seeds 1-7 0.257 m RMS from the goal against
# 0.259 m, 4 of 7 within 0.30 m against 5. 3 s at every speed, in every direction, stays.
# The odometry scale starts at its calibration (health.init_odometry_scale_error): on the
# PyBullet sand the slip-corrected wheels read 13-16 % fast (k after 30 s, seeds 1-3); from 0
# the filter needed 15-20 s of GPS velocity to learn it, the speed estimate 3-9 % high meanwhile
# and the rover as much slower. Calibrate it on the soil: k after a straight of 30 s or more.
# The heading noise (3 deg slow, 0.5 deg white) covers the simulator's compass (sensors.yaml
# heading: 2 deg slow + 2 deg once per turn + 0.2 deg white; ArduPilot accepts a calibration
# to a 16 mG fit, 4.7 deg at the ERC site's 195 mG horizontal field): test ratios below 0.25
# through the pivot; seeds 1-10 ended 0.279 -> 0.283 m RMS from the goal with it on (7 of 10
# within 0.30 m either way).
# The start (start_horizontal_sigma_m 0.3): the rover sets off with 0.2-0.7 m of error (seed
# 8: 0.51 m; its 1.57 m is the first fix, logged at alignment); standing 5 s longer helps the
# goal little (offline, 60 runs: 0.244 -> 0.236 m RMS, σ at the stop unchanged), because the
# start's average is forgotten by the goal, 18 m on (the heading and scale are learnt there).
# What is possible (sitl_bridge/sensors/bound.py): an estimator knowing the motion exactly
# would end 0.17 m RMS from the truth on the SITL runs' own fixes (seeds 1-10), 9 runs in 10
# within 0.30 m; the filter 0.23 m at the stop, as offline (0.25 m against 0.18 m, 30 runs,
# 8 in 10 within 0.30 m), where a filter told the offline streams' true noises does 0.227 m.
process:
  gyro_noise: 0.002  # [1e-06, 1] rad/s/sqrt(Hz); yaw-rate noise: gyro noise plus tilt and vibration
  accel_noise: 0.05  # [1e-05, 10] m/s^2/sqrt(Hz); forward acceleration noise, unmodelled terms included
  lateral_speed_noise: 0.005  # [0, 5] m/s/sqrt(Hz); sideways sliding of the chassis driving straight
  lateral_turn_noise: 0.05  # [0, 5] m/s/sqrt(Hz) per rad/s; extra sideways sliding per unit of yaw rate
  gyro_bias_walk: 0.0001  # [0, 0.1] rad/s/sqrt(s); yaw-rate bias random walk
  accel_bias_walk: 0.001  # [0, 1] m/s^2/sqrt(s); forward accelerometer bias random walk
  odometry_scale_walk: 0.001  # [0, 1] 1/sqrt(s); random walk of the odometry scale error (soil changes)
  max_dt_s: 0.1  # [0.001, 1] s; longest prediction step; longer IMU gaps are clamped
gps:
  delay_s: 0.2  # [0, 0.5] s; age of a fix on arrival (EK3_GPS_DELAY 220 ms): aligned to it
  pos_noise_m: 0.5  # [0.05, 50] m; floor of the white position noise per axis (EK3_POSNE_M_NSE)
  vel_noise_mps: 0.1  # [0.01, 10] m/s; floor of the velocity noise per axis (u-blox Doppler)
  bias_sigma_m: 0.1  # [0, 20] m; receiver's slowly drifting position error per axis, 1σ
  bias_time_constant_s: 120.0  # [1, 10000] s; its correlation time (a Gauss-Markov state of the filter)
  pos_gate_sigma: 5.0  # [1, 100] sigma; position innovation gate
  vel_gate_sigma: 5.0  # [1, 100] sigma; velocity innovation gate
  min_fix_type: 3  # [2, 6]; GPS_FIX_TYPE needed to use a fix (3 = 3D)
  min_satellites: 6  # [4, 30]; satellites needed to use a fix
  max_h_acc_m: 5.0  # [0.1, 100] m; fixes reporting a worse horizontal accuracy are not used
  glitch_timeout_s: 7.0  # [0.5, 120] s; position rejected this long: accept the GPS as having moved on
  glitch_radius_m: 25.0  # [1, 500] m; innovation spread above which the GPS is accepted (GLITCH_RAD)
  lost_timeout_s: 1.0  # [0.2, 30] s; no usable fix this long: dead reckoning
odometry:
  speed_noise_mps: 0.02  # [0.001, 5] m/s; forward-speed noise of the wheel encoders at no slip
  slip_noise_gain: 1.0  # [0, 100]; extra noise per unit of |slip ratio| × wheel speed
  turn_noise_gain: 1.0  # [0, 100]; extra noise per m/s of half the left-right speed difference (skid)
  gate_sigma: 5.0  # [1, 100] sigma; odometry innovation gate
  scale_min_speed_mps: 0.1  # [0, 5] m/s; mean wheel speed below which odometry leaves the scale state alone
  stationary_speed_mps: 0.005  # [0, 0.5] m/s; both sides slower than this: standing still, gyro bias fused
  stationary_rate_noise: 0.002  # [1e-05, 1] rad/s; yaw-rate noise when standing still (vibration, wind)
heading:
  use: fuse  # one of init, fuse, off; autopilot yaw: initial heading only, fused continuously, or unused
  noise_deg: 3.0  # [0.1, 90] deg; slowly varying autopilot yaw error, 1σ (compass, its EKF)
  bias_time_constant_s: 300.0  # [1, 10000] s; its correlation time (a Gauss-Markov state of the filter)
  white_noise_deg: 0.5  # [0.01, 30] deg; fast autopilot yaw noise, 1σ, at the fusion interval
  interval_s: 0.2  # [0, 60] s; fuse it at most this often (its fast noise is white at this rate)
  gate_sigma: 5.0  # [1, 100] sigma; heading innovation gate
health:
  max_horizontal_sigma_m: 2.5  # [0.1, 100] m; above this 1σ position uncertainty the rover holds
  resume_horizontal_sigma_m: 1.5  # [0.05, 100] m; after that, fit to drive again only below this (hysteresis)
  start_horizontal_sigma_m: 0.3  # [0.01, 100] m; the rover first drives only below this 1σ uncertainty
  signal_rate_hz: 1.0  # [0, 10] Hz; state, σ and innovation test ratios as NAMED_VALUE_FLOAT (0: off)
  init_speed_sigma_mps: 0.1  # [0.001, 10] m/s; initial speed uncertainty
  init_gyro_bias_sigma_degps: 0.5  # [0, 20] deg/s; initial gyro bias uncertainty
  init_accel_bias_sigma_mps2: 0.2  # [0, 5] m/s^2; initial accelerometer bias uncertainty
  init_odometry_scale_error: 0.15  # [-0.5, 0.5]; odometry scale error k at the start: how fast the encoders read on this soil (calibrated)
  init_odometry_scale_sigma: 0.05  # [0, 1]; initial uncertainty of the slip-corrected odometry scale (wheels may read 10-15 % fast)
output:
  time_constant_s: 3.0  # [0, 5] s; the filter's corrections reach the controllers with this lag (EK3_TAU_OUTPUT); 0: at once
