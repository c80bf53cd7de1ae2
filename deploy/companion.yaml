# Anacleto companion: the one config file of the deployed rover (/etc/anacleto/companion.yaml).
# Keys are the long options of `anacleto-companion --help`; the command line overrides them.

# The Cube's TELEM2 wired to the Pi's UART (GPIO 14/15), MAVLink 2 at 921600 baud
# (SERIAL2_BAUD 921 on ArduPilot, SER_TEL2_BAUD 921600 on PX4: see the .parm/.params files).
autopilot: /dev/serial0
baud: 921600

# Parameters: vehicle.yaml, wiring.yaml, tuning/*.yaml (copied from the repository's params/).
params: /etc/anacleto/params

# Navigation state: the companion's own filter fusing the Cube's IMU and GPS with the wheel
# encoders ("ekf"), or the Cube's EKF as it reports it ("autopilot").
state-source: ekf

# Motor drives: the four RoboClaw units named by 99-anacleto.rules ("roboclaw"), or throttle
# sent to the Cube's outputs ("autopilot-outputs", for a rover whose RoboClaws read PWM).
actuators: roboclaw

# Run logs (run.csv and link.tlog in a new run-NNN directory per start) and GCS-set parameters.
log-dir: /var/log/anacleto
state-dir: /var/lib/anacleto

log-level: info

# Rover–drone cooperation (companion/coop/README.md): the drone's telemetry radio or its
# autopilot's companion port. Leave commented out on a rover without a drone.
# drone-url: /dev/ttyUSB0:57600
