# Active suspension (companion/suspension, SPEC §7). Every key: [range] unit; meaning.
# A cascade: the pitch, roll and height loops output corrections of the chassis angle (rad)
# and height (m); the mixer turns them into hip-angle targets from the leg geometry at the
# current pose; a stiff joint PD (joint:) with the weight feed-forward turns those into hip
# torques. kp 1 asks for the whole error each tick, the joint loop and the chassis' inertia
# set the pace; the integrators take out what the joint loop's offset leaves. Pitch kp 2,
# kd 0.3 s: tuned with the companion driving through the RoboClaws (tests/
# test_integration_sitl_suspension.py), whose speed loop steps the wheel torque at its slew
# rate; roll's kp 1, kd 0.05 s left a 1.5 deg rock at each start, these keep 0.5. Ride height:
# the reference point (hip height) above the ground; 0.43 m is the nominal pose (alpha 70 deg,
# beta 80 deg). joint.kd is kept below the bound of a 50 Hz loop on a hip carrying its corner
# (kd dt / I under 2).
# Loads: the hip torque last commanded is a weak measurement (sigma 30 N m, of the order of
# the holding torque): a 300:1 gearbox's friction, and the motor's back-EMF against the hip's
# motion, part it from the torque at the joint; the knee springs and the wheel torques carry
# the estimate, a wheel torque only up to what its load can transmit (friction_coefficient, the
# soil figure of params/tuning/traction.yaml): past it the wheel spins up. rolling_resistance is the soil's compaction resistance over the normal load,
# as params/sim/planar.yaml; it acts through the axle, so the wheel torque balances only
# the shear (companion/suspension/loads.py).
# When the hip range runs out, pitch is kept first, then roll, then height
# (companion/suspension/mixing.py says why).
mode: active  # one of active, hold; active loops, or every hip held at joint.alpha
pitch:
  target_deg: 0.0  # [-15, 15] deg; angle held when no manoeuvre asks
  kp: 2.0  # [0, 20]; correction per unit of angle error
  ki_per_s: 6.0  # [0, 50] 1/s; integral gain
  kd_s: 0.3  # [0, 5] s; derivative gain on the gyro's rate
  i_max_deg: 15.0  # [0, 45] deg; integrator limit (the steepest slope levelled)
  out_max_deg: 20.0  # [0, 60] deg; loop output limit
roll:
  target_deg: 0.0  # [-15, 15] deg; angle held when no manoeuvre asks
  kp: 1.0  # [0, 20]; correction per unit of angle error
  ki_per_s: 6.0  # [0, 50] 1/s; integral gain
  kd_s: 0.05  # [0, 5] s; derivative gain on the gyro's rate
  i_max_deg: 15.0  # [0, 45] deg; integrator limit (the steepest slope levelled)
  out_max_deg: 20.0  # [0, 60] deg; loop output limit
height:
  target_m: 0.43  # [0.15, 1] m; reference point above the ground plane
  kp: 1.0  # [0, 20]; correction per unit of height error
  ki_per_s: 1.0  # [0, 50] 1/s; integral gain
  kd_s: 0.05  # [0, 5] s; derivative gain on the legs' rate
  i_max_m: 0.15  # [0, 1] m; integrator limit
  out_max_m: 0.2  # [0, 1] m; loop output limit
  weight_feedforward: true  # true or false; hold the weight with a feed-forward from the load model
mixing:
  leg_torque_max_nm: 80.0  # [1, 1000] N m; leg torque limit (also capped by the leg motor's stall torque)
  priority: pitch_roll_height  # one of pitch_roll_height, roll_pitch_height; order in which the joint range keeps the loops
  alpha_margin_deg: 3.0  # [0, 30] deg; hip targets stay this far inside the joint limits
  traction_feedforward: true  # true or false; cancel the hip moment of the wheels' drive forces
joint:
  alpha_deg: 70.0  # [0, 120] deg; hip angle every leg holds in mode hold
  kp_nm_per_rad: 400.0  # [0, 100000] N m/rad; joint stiffness
  kd_nms_per_rad: 8.0  # [0, 10000] N m s/rad; joint damping
loads:
  use_knee_springs: true  # true or false; use the knee springs' torque (from beta) as a measurement
  use_hip_torques: true  # true or false; use the hip torques last commanded as a measurement
  use_wheel_torques: true  # true or false; use the wheel torques last commanded as a measurement
  use_accelerometer: false  # true or false; balance the measured specific force, not gravity alone
  knee_sigma_nm: 2.0  # [0.01, 100] N m; knee spring torque uncertainty
  hip_sigma_nm: 30.0  # [0.01, 100] N m; hip torque uncertainty (gearbox friction)
  wheel_sigma_nm: 0.5  # [0.01, 100] N m; wheel torque uncertainty
  prior_sigma_n: 60.0  # [1, 10000] N; spread of contact forces about the equal-compliance share
  end_stop_margin_deg: 3.0  # [0, 30] deg; knee readings this close to a stop are not used
  friction_coefficient: 0.6  # [0.05, 2]; a wheel torque tells the contact force only up to mu N r
  rolling_resistance: 0.06  # [0, 1]; soil compaction resistance over normal load, through the axle
  resistance_sharpness_s_per_m: 50.0  # [0.1, 10000] s/m; k of the resistance's smoothed sign (2/pi) atan(k r omega)
