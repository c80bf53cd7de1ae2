# Simulated autopilot sensors (SITL only): the Cube's IMU and a u-blox M8/M9-class GPS.
# Every key: [range] unit; meaning. Schema: sitl_bridge/sensors/params.py.
#
# IMU: ICM-20602-class noise densities (4 mdps/√Hz, 100 µg/√Hz), read through the autopilot's
# 20 Hz low-pass; biases are what is left after the autopilot's start-up calibration.
# GPS: 1.5 m white + 0.1 m slowly drifting error per axis is about 1.8 m CEP; fixes arrive
# 0.2 s old at 5 Hz. The split is kind to the filter: a real receiver's error is more
# correlated in time (metres over minutes). Raise bias_sigma_m (and the filter's) to test that;
# no filter then beats the receiver's slow error without a second absolute reference.
# `mode: perfect` removes noise, bias and latency; the events below (one outage, one glitch,
# by simulated time; duration 0 = none) apply in both modes.
mode: realistic  # one of perfect, realistic; perfect: truth; realistic: noise, bias, latency
imu:
  rate_hz: 50.0  # [1, 1000] Hz; rate the bridge samples the IMU at
  bandwidth_hz: 20.0  # [1, 500] Hz; noise bandwidth of the autopilot's IMU low-pass (INS_*_FILTER)
  gyro_noise_density: 7.0e-5  # [0, 0.1] rad/s/sqrt(Hz); gyro white noise density (4 mdps/√Hz)
  gyro_bias_sigma_degps: 0.1  # [0, 10] deg/s; gyro turn-on bias left after the autopilot's calibration, 1σ
  gyro_bias_walk: 2.0e-5  # [0, 0.01] rad/s/sqrt(s); gyro bias random walk (rate random walk)
  accel_noise_density: 0.001  # [0, 1] m/s^2/sqrt(Hz); accelerometer white noise density (100 µg/√Hz)
  accel_bias_sigma_mps2: 0.05  # [0, 2] m/s^2; accelerometer bias left after calibration, 1σ
  accel_bias_walk: 0.0001  # [0, 0.1] m/s^2/sqrt(s); accelerometer bias random walk
gps:
  rate_hz: 5.0  # [1, 20] Hz; navigation rate (ArduPilot GPS_RATE_MS 200)
  latency_s: 0.2  # [0, 1] s; age of a fix when it is delivered (EK3_GPS_DELAY is 220 ms)
  horizontal_noise_m: 1.5  # [0, 20] m; white position noise per horizontal axis, 1σ
  vertical_noise_m: 2.5  # [0, 40] m; white altitude noise, 1σ
  bias_sigma_m: 0.1  # [0, 20] m; slowly drifting position error per horizontal axis, 1σ
  bias_time_constant_s: 120.0  # [1, 10000] s; correlation time of the drifting error (Gauss-Markov)
  velocity_noise_mps: 0.1  # [0, 5] m/s; white Doppler velocity noise per axis, 1σ
  satellites: 12  # [0, 64]; satellites used with a good sky view
  hdop: 0.9  # [0.5, 50]; horizontal dilution of precision with that view
  outage_satellites: 3  # [0, 64]; satellites seen during an outage
heading:
  bias_sigma_deg: 2.0  # [0, 90] deg; slowly varying yaw error, 1σ (ground anomaly, declination, currents)
  bias_time_constant_s: 300.0  # [1, 100000] s; its correlation time (first-order Gauss-Markov)
  hard_iron_deg: 2.0  # [0, 45] deg; once-per-turn error left by the compass calibration, amplitude
  noise_deg: 0.2  # [0, 30] deg; white noise of the reported yaw, 1σ
events:
  outage_start_s: 0.0  # [0, 1e+06] s; start of a GPS outage (no fix)
  outage_duration_s: 0.0  # [0, 1e+06] s; its length; 0 for no outage
  glitch_start_s: 0.0  # [0, 1e+06] s; start of a position glitch
  glitch_duration_s: 0.0  # [0, 1e+06] s; its length; 0 for no glitch
  glitch_north_m: 0.0  # [-1000, 1000] m; glitch offset, north
  glitch_east_m: 0.0  # [-1000, 1000] m; glitch offset, east

