# Traction control (companion/traction, SPEC §8). Every key: [range] unit; meaning.
# Each side's torque from motion control is split between its front and rear wheel in
# proportion to the estimated normal loads (params/tuning/suspension.yaml, loads:), corrected
# by measured slip, and limited to mu N r per wheel. mode: equal turns it off (half each).
# mu = 0.6 is a loose-sand figure for a grousered wheel (Wong's dry sand, phi = 28 deg, gives
# tan(phi) = 0.53 from soil shear alone; cohesion and grousers add a little).
# load_floor and share_rate_max_per_s keep the split from following an estimate that swings
# (companion/traction/split.py): on the thesis run's pivot-to-drive hand-over the estimate
# dipped to zero on one wheel per side, and the mu N r limit then gave the other wheel the
# side's whole torque. A pivot's real load shift (SPEC §8) is a third of the static share and
# builds over a second: both pass through.
mode: load  # one of load, equal; split each side by estimated load, or equally (off)
min_share: 0.1  # [0, 0.5]; least fraction of a side's torque any wheel keeps
friction_coefficient: 0.6  # [0.05, 2]; usable traction: no wheel is asked for more than mu N r
wheel_torque_max_nm: 40.0  # [0.5, 500] N m; wheel torque limit (also capped by the motor's stall torque)
load_time_constant_s: 0.05  # [0, 5] s; low-pass on the load estimate before it splits torque
load_floor: 0.4  # [0, 1]; least load any wheel is taken to carry, over the static share (sum/4)
share_rate_max_per_s: 1.5  # [0, 100] 1/s; fastest change of a side's front share; 0 means no limit
slip:
  enabled: true  # true or false; lower the share of a wheel that slips in the torque's direction
  threshold: 0.15  # [0, 1]; slip ratio tolerated before correcting
  gain: 2.0  # [0, 50]; share reduction per unit of slip over threshold
  min_factor: 0.3  # [0, 1]; least a slipping wheel's share is scaled to
  time_constant_s: 0.2  # [0, 10] s; first-order response of the correction
  min_speed_mps: 0.05  # [0.001, 1] m/s; below this wheel and ground speed, slip is not measured

