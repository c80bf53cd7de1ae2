# Guidance tuning: L1 path following and the manoeuvre state machine (SPEC §6).
# Every key: [range] unit; meaning. Degrees here become radians once, at load.
#
# Tuned on the planar model of params/sim/planar.yaml (loose sand) at the 50 Hz loop rate.
# L1: damping 1/sqrt(2) gives Park-Deyst-How's gain 2; a 6 s period puts L1 at 0.68 m at the
# 0.5 m/s cruise, about two track widths, short enough that the swing after a pivot stays
# under 0.2 m. The cross-track integrator is five times ArduPilot's L1_XTRACK_I default: the
# rover is slow and its L1 short, so 0.02 /s would need 100 m of leg to take out an offset.
# Manoeuvres: pivot (ROTATE) at 25 deg/s, inside SPEC 1's 0.1-0.5 rad/s: on loose sand a pivot
# is limited by the soil's shear, not the motors (the PyBullet rover tops out near 29 deg/s at
# full steering), and a rate it can hold keeps the yaw-rate integrator out of saturation. The
# pivot ends at |eta| < 30 deg rather than the thesis' 60 (at 60 the rover swung +-20 deg/s
# across the line): the turn MOVE has left to take out while it speeds up rocked the chassis
# at cruise speed. On the PyBullet thesis run with the filter (seeds 1-6), ending at 40 deg the
# roll after the pivot reached 0.39-0.74 deg, at 30 deg 0.28-0.48, at 25 deg 0.22-0.40 but
# 0.4 s slower. The L1 floor sets how far the cross-track at the pivot's end moves its exit
# heading (eta_1 = asin(xtrack / L1): 18 deg for the 9 cm of seed 6 at 0.3 m; exit headings
# spread over 28 deg at 0.3 m, 17 deg at 0.5 m, where the roll after the pivot fell to
# 0.23-0.35); it stays at 0.3 m because at 0.5 m the rover, straighter sooner, overshoots the
# 0.5 m/s cruise to 0.533 m/s at the end of the speed ramp (0.520 at 0.3 m, 0.516 before; a
# speed-loop matter). The lateral acceleration after the pivot (0.11-0.13 m/s^2 on every
# seed) did not tell the rocking runs from the calm ones.
# Braking profile sqrt(2 a d) inside the approach radius, from the cruise speed (the approach
# ceiling at 0.5 pays for the 30 deg exit).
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
  period_s: 6.0  # [1, 120] s; L1 period T (mode period)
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
  rotate_exit_deg: 30.0  # [1, 170] deg; ROTATE ends when |η| falls below this (thesis: 60°)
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
