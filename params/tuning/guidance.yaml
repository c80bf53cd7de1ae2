# Guidance tuning: L1 path following and the manoeuvre state machine (SPEC §6).
# Every key: [range] unit; meaning. Degrees here become radians once, at load.
#
# Tuned on the planar model of params/sim/planar.yaml (loose sand) at the 50 Hz loop rate.
# L1: damping 1/sqrt(2) gives Park-Deyst-How's gain 2; a 5.5 s period puts L1 at 0.62 m at the
# 0.5 m/s cruise, about two track widths. The cross-track integrator is five times ArduPilot's
# L1_XTRACK_I default: the rover is slow and its L1 short, so 0.02 /s would need 100 m of leg to
# take out an offset.
# Manoeuvres: pivot (ROTATE) at 25 deg/s, inside SPEC 1's 0.1-0.5 rad/s: on loose sand a pivot
# is limited by the soil's shear, not the motors (the PyBullet rover holds ~24 deg/s on a 25 or
# a 28 deg/s command), and a rate it can hold keeps the yaw-rate integrator out of saturation.
# In a pivot, and in the MOVE after it until MOVE's speed is reached, L1 is sized for that speed
# rather than the ground speed (guidance/core.py `_planned_speed`): sized at rest, for the
# floor's 0.3 m, L1 put the track's intercept at the 45 deg capture angle whenever the pivot
# ended with the cross-track near the floor, and swung it back as the rover sped up and L1
# grew: an S-turn, the yaw-rate command reversing from -19 to +26 deg/s at 0.37 m/s under full
# side torque. That was the 1.52 deg roll and 1.1 s lost of seed 8 on the PyBullet thesis run
# with the filter (the filter's output moves 0.30 m sideways during its pivot; 0.28 m of
# cross-track at the end), and its overshoot of the cruise to 0.541 m/s (0.516 so sized). Measured
# there (seeds 1-10; before: 40.28-43.88 s, roll up to 1.52 deg; planar bench cross-track RMS square
# 0.0419 m, slalom 0.0463):
#   L1 so sized, period 6 s, exit 30 deg: roll 0.25-0.49 deg, seed 8 42.76 s, others <= 41.9 s;
#     square 0.0429 m, slalom 0.0477
#   exit 40 / 45 deg, period 6 s: seed 8 42.32 / 42.20 s; square 0.0439 / 0.0446 m
#   exit 45 deg, period 5.5 s: 40.10-41.52 s, seed 8 42.38 s, roll <= 0.47 deg; square 0.0395 m,
#     slalom 0.0443; but with perfect state the truth speed overshot to 0.521 m/s after the
#     longer rolling turn-in (0.518 at 40 deg)
#   exit 45 deg, period 5 s: seed 8 42.64 s, roll 0.46 deg; square 0.0360 m, slalom 0.0420
#   exit 45 deg, period 5.5 s, L1 sized at rest as before: seed 8 2.73 deg roll, 43.66 s
#   exit 40 deg, period 5.5 s (these values): 40.12-41.64 s, seed 8 42.46 s; roll 0.25-0.42 deg,
#     pitch 0.25-0.34; square 0.0391 m, slalom 0.0451; perfect state 40.66 s, 0.024 m
# With the S-turn gone the exit no longer rocks the chassis as it did at 40 deg before (0.39-0.74
# deg roll). Seed 8 stays 0.46 s over 42 s on the estimate: its pivot lasts 4.5 s against 3.5 on
# the other seeds while the filter's output moves 0.30 m sideways (the pivot chases the heading
# that offset asks for), and the output falls from 0.24 m ahead of the truth along the track to
# 0.11 m behind it during the drive (0.7 s more of road). A 28 deg/s pivot command did not
# shorten the pivot (the rover holds ~24 deg/s either way).
# A yaw-rate setpoint ramp (ArduPilot's ATC_STR_ACC_MAX) at 1 rad/s^2 did not help: its lag
# deepened the S-turn (seed 8: 1.06 deg, 44.28 s). The lateral acceleration after the pivot
# (0.11-0.13 m/s^2 on every seed) did not tell the rocking runs from the calm ones: the roll came
# from the reversal of the side torques, not from v w (ATC_TURN_MAX_G would not have bitten).
# Braking profile sqrt(2 a d) inside the approach radius, from the cruise speed (0.4 m/s^2 in
# place of 0.3 saved 0.02 s on seed 8: the frozen approach's last centimetres set its time).
# stop_radius must stay below the final-position tolerance (0.10 m in the thesis scenario).
# Final approach: within steer_freeze_radius the heading is held and the rover brakes on the
# distance along it, stopping abeam of the point; STOP once below stopped_speed there (it
# coasts ~1 cm more). On the PyBullet thesis run (truth and filter seeds 1-5) the steering
# froze at 0.19-0.20 m with the point 0-1.4 cm beside the heading (L1 points the rover at it:
# |eta| <= 4 deg there) and L1 had asked for at most 18 deg/s outside; nearer, L1 at the point
# saturated the yaw rate at 60 deg/s in the last 5-10 cm (also on the truth state), reached
# STOP at 0.2 m/s and pivoted when the filter moved the point beside the rover.
l1:
  mode: period  # one of period, distance; L1 from period and damping, or a fixed distance
  period_s: 5.5  # [1, 120] s; L1 period T (mode period)
  damping: 0.70710678  # [0.3, 2]; L1 damping ζ; the gain is 4ζ²
  distance_m: 1.5  # [0.1, 50] m; fixed L1 distance (mode distance)
  min_distance_m: 0.3  # [0.05, 50] m; L1 never shorter than this on a leg
  capture_angle_deg: 45.0  # [5, 90] deg; steepest approach to the track from far off it
  behind_start_angle_deg: 135.0  # [90, 180] deg; behind the start point this far off the track: aim at it
  indecision_angle_deg: 162.0  # [90, 180] deg; beyond this |η| a flip of its sign is noise: keep turning
  min_speed_mps: 0.1  # [0.01, 2] m/s; below this ground speed the heading stands in for the course
  xtrack_i_gain_per_s: 0.1  # [0, 1] 1/s; cross-track integrator gain (0 = off), as ArduPilot L1_XTRACK_I
  xtrack_i_window_deg: 5.0  # [0.1, 45] deg; integrate only while the track angle to the L1 point is below
  xtrack_i_limit_deg: 5.73  # [0, 30] deg; cross-track integrator clamp
manoeuvre:
  rotate_exit_deg: 40.0  # [1, 170] deg; ROTATE ends when |η| falls below this (thesis: 60°)
  rotate_enter_deg: 90.0  # [2, 179] deg; MOVE or APPROACH turns to ROTATE above this |η|
  rotate_rate_degps: 25.0  # [1, 180] deg/s; turn rate on the spot
  cruise_speed_mps: 0.5  # [0.01, 0.5] m/s; MOVE speed (0.5 m/s competition cap)
  turn_speed_floor: 0.3  # [0, 1]; MOVE speed scales with cos η down to this share of cruise (1 = off)
  max_yaw_rate_degps: 60.0  # [1, 180] deg/s; L1 yaw rate clamp
  approach_radius_m: 0.6  # [0.05, 20] m; APPROACH within this of the final point
  approach_exit_radius_m: 0.9  # [0.05, 30] m; back to MOVE beyond this (hysteresis)
  approach_speed_mps: 0.5  # [0.01, 0.5] m/s; APPROACH speed ceiling
  approach_min_speed_mps: 0.05  # [0.005, 0.5] m/s; APPROACH speed floor, so the rover arrives
  approach_decel_mps2: 0.3  # [0.01, 5] m/s^2; braking profile v = sqrt(2 a d) towards the stop radius
  stop_radius_m: 0.02  # [0.005, 5] m; STOP within this of the final point
  steer_freeze_radius_m: 0.2  # [0.005, 5] m; APPROACH holds the heading within this of the final point
  stopped_speed_mps: 0.1  # [0.001, 0.5] m/s; at rest below this ground speed: a frozen APPROACH may STOP
  stop_exit_radius_m: 0.3  # [0.01, 10] m; STOP is left only when pushed beyond this
pure_pursuit:
  lookahead_gain_s: 1.0  # [0.01, 20] s; lookahead = gain x speed
  lookahead_min_m: 1.0  # [0.05, 50] m; lookahead floor
  lookahead_max_m: 10.0  # [0.1, 100] m; lookahead ceiling
