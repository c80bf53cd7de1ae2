# Anacleto wiring: serial ports on the Raspberry Pi, RoboClaw units and channels, knee sensors.
# Read by the companion and by the SITL bridge (which emulates the same units on ptys and
# overrides the device paths with --ports-file). Schema and meaning: companion/params/wiring.py.
#
# Devices are the stable names given by deploy/udev rules (one USB RoboClaw 2x45 per port, so
# every unit keeps the factory address 0x80). Wheel numbering (thesis eq. 3.5-3.6):
# 1 rear-left, 2 front-left, 3 front-right, 4 rear-right. direction -1: a positive duty on the
# wire turns that motor backwards (right-side motors are mounted mirrored).
# alpha_at_zero_deg: the hip angle at which a leg encoder reads 0, i.e. the hip's lower stop
# (vehicle.yaml leg.alpha_min_deg) against which the hips are homed at start-up before the
# encoders are reset (deploy/README.md, "Homing the hips"). Measure it on the assembled rover.
ports:
  wheels_front: {device: /dev/roboclaw_wheels_front, baud: 115200}
  wheels_rear: {device: /dev/roboclaw_wheels_rear, baud: 115200}
  legs_front: {device: /dev/roboclaw_legs_front, baud: 115200}
  legs_rear: {device: /dev/roboclaw_legs_rear, baud: 115200}
  knee_sensors: {device: /dev/anacleto_knee_sensors, baud: 115200}
actuators:
  wheel_2: {port: wheels_front, address: 0x80, channel: M1, direction: 1}
  wheel_3: {port: wheels_front, address: 0x80, channel: M2, direction: -1}
  wheel_1: {port: wheels_rear, address: 0x80, channel: M1, direction: 1}
  wheel_4: {port: wheels_rear, address: 0x80, channel: M2, direction: -1}
  leg_2: {port: legs_front, address: 0x80, channel: M1, direction: 1, alpha_at_zero_deg: 20.0}
  leg_3: {port: legs_front, address: 0x80, channel: M2, direction: -1, alpha_at_zero_deg: 20.0}
  leg_1: {port: legs_rear, address: 0x80, channel: M1, direction: 1, alpha_at_zero_deg: 20.0}
  leg_4: {port: legs_rear, address: 0x80, channel: M2, direction: -1, alpha_at_zero_deg: 20.0}
# Knee potentiometers (beta, 0 = straight leg) on the sensor board: 10-bit ADC, 270 deg pots
# (1023 / 270 = 3.79 counts/deg); right-side pots are mounted mirrored. Calibrate counts_at_zero
# with the leg held straight against its end stop.
knee_sensors:
  port: knee_sensors
  address: 0x90
  adc_max_counts: 1023
  knees:
    knee_1: {input: 0, counts_at_zero: 300, counts_per_deg: 3.79}
    knee_2: {input: 1, counts_at_zero: 300, counts_per_deg: 3.79}
    knee_3: {input: 2, counts_at_zero: 723, counts_per_deg: -3.79}
    knee_4: {input: 3, counts_at_zero: 723, counts_per_deg: -3.79}
link:
  reply_timeout_s: 0.02  # [0.002, 1] s; longest wait for a whole reply before an attempt fails
  retries: 2  # [0, 10]; extra attempts after a failed exchange
  # Off: the wheel units' encoders (78) are read with the health (1/s), a round trip less per
  # wheel port and tick; odometry takes the speeds (108), read every tick, and nothing steers
  # on a wheel's position. The hips' encoders are read every tick either way.
  wheel_positions_every_tick: false
# The units' velocity PID as set in Motion Studio (commands 35-40 use it). QPPS: 48 counts/rev x
# gear ratio 100 (wheels) or 300 (legs) at the motors' no-load speed at 24 V, about 6100 counts/s.
speed_control:
  wheel_qpps: 6100  # [1, 1e+07] counts/s; wheel encoder speed at full duty (QPPS)
  leg_qpps: 6100  # [1, 1e+07] counts/s; leg encoder speed at full duty
  kp: 1.0  # [0, 100] duty; proportional gain per QPPS of speed error
  ki: 2.0  # [0, 1000] duty/s; integral gain per QPPS of error per second
