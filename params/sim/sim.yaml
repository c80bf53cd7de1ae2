# Simulation settings (SITL only). Every key: [range] unit; meaning. Schema: sitl_bridge/params.py.
#
# physics: 150 Hz is 3 steps per 50 Hz control tick (checked at start-up) and keeps the
# PyBullet plant above 50x real time on two cores (sitl_bridge/physics/bench.py; 200 Hz runs
# at about 40x). The stiff parts do not limit the step: the motors' back-EMF slopes are
# integrated implicitly, the tyre forces and knee-stop damping are capped at the explicit
# stability bound. The shear's cap binds at small slip, so the step shows in the slip at
# 0.5 m/s on flat sand: 12.8 % at 150 Hz (the cap grows with a wheel's load up to 1.25 static
# shares, so the shear stays proportional to the load), 7.1 % (the law alone) from 500 Hz.
# contact: loose dry sand. Shear coefficient about tan(phi) of sand (phi = 28 deg, Wong's
# dry-sand set, SPEC section 13) -> 0.5; lateral 0.45 and compaction resistance 0.06 as the
# planar model (params/sim/planar.yaml). The longitudinal sharpness puts the slip at the
# self-propelled point (shear = resistance) near 7 % at 0.5 m/s and keeps the rover at rest
# stable with 8 solver iterations; the lateral one makes a wheel pushed sideways reach 90 %
# of its friction at about 0.2 m/s. Spheres for wheels: a flat cylinder on flat ground makes
# Bullet's contact points jump between the tyre's edges, rocking the load across diagonals.
# terrain: kind flat | slope | bumps | file (the heightfield file is given to the bridge).
physics:
  rate_hz: 150.0  # [50, 10000] Hz; physics step rate (whole multiple of control)
  seed: 1  # [0, 2.14748e+09]; seed of every random process in the simulation
  solver_iterations: 8  # [1, 200]; PyBullet constraint solver iterations per step (its default is 50)
  implicit_motor_slope: true  # true or false; integrate each motor's back-EMF slope implicitly over a step (stable at any step)
  explicit_damping_limit: 1.0  # [0.1, 2]; largest c·dt/I of an explicit joint damper; stiffer ones are capped
contact:
  law: coulomb  # one of coulomb; tangential force law (sitl_bridge.physics.contact)
  mu_traction: 0.5  # [0, 2]; Coulomb coefficient of the longitudinal (shear) force, μ_x
  mu_lateral: 0.45  # [0, 2]; Coulomb coefficient of the lateral (sliding) force, μ_y
  rolling_resistance: 0.06  # [0, 1]; compaction resistance over normal load, through the wheel centre
  traction_sharpness_s_per_m: 5.0  # [0.1, 10000] s/m; k_s of the longitudinal smoothed sign (2/π) atan(k_s s_t)
  lateral_sharpness_s_per_m: 30.0  # [0.1, 10000] s/m; k_s of the lateral smoothed sign (2/π) atan(k_s s_l)
  resistance_sharpness_s_per_m: 200.0  # [0.1, 100000] s/m; k_s of the rolling resistance's sign of the wheel's travel
  combine: ellipse  # one of independent, ellipse; independent: thesis, per axis; ellipse: shear limited to the friction ellipse
  wheel_shape: sphere  # one of sphere, cylinder; collision shape of the wheels: sphere (one smooth contact point) or cylinder
  ground_friction: 0.5  # [0, 2]; PyBullet friction of the ground for anything but the wheels
  stiffness_n_per_m: 0.0  # [0, 1e+08] N/m; normal contact stiffness of the ground (0: PyBullet's rigid)
  damping_n_s_per_m: 0.0  # [0, 1e+06] N s/m; normal contact damping (used with a non-zero stiffness)
terrain:
  kind: flat  # one of flat, slope, bumps, file; flat, slope, seeded bumps, or a heightfield
  slope_deg: 10.0  # [0, 45] deg; slope angle (kind slope)
  uphill_heading_deg: 0.0  # [-180, 180] deg; direction the slope rises toward, clockwise from north
  bump_height_m: 0.06  # [0, 1] m; peak-to-valley height of the bumps
  bump_wavelength_m: 0.8  # [0.05, 20] m; typical spacing of the bumps (low-pass cut-off wavelength)
  flat_radius_m: 1.0  # [0, 100] m; bump-free disc around home
  extent_m: 48.0  # [1, 1000] m; side of the square heightfield
  cell_m: 0.1  # [0.005, 5] m; heightfield cell size (bumps and files)
spawn:
  drop_height_m: 0.05  # [0, 2] m; wheel clearance above the ground at the start
  north_m: 0.0  # [-10000, 10000] m; start of the chassis reference point, north
  east_m: 0.0  # [-10000, 10000] m; start of the chassis reference point, east
  yaw_deg: 0.0  # [-180, 180] deg; start heading, clockwise from north
battery:
  initial_soc: 1.0  # [0, 1]; state of charge at the start
  idle_load_w: 15.0  # [0, 1000] W; electronics drawn from the pack: Pi 4, Cube, radios, LiDAR
