"""The `ekf` state source: the companion's own filter (`companion.estimation`) fed from the link.

Per tick it gathers what arrived since the last one: HIGHRES_IMU samples (SI already: m/s²,
rad/s, body FRD), ATTITUDE, GPS_RAW_INT fixes, and the wheel encoders' odometry, and runs
`estimation.run_tick`. Time base: the autopilot's boot time carried by the messages (IMU
`time_usec`, ATTITUDE `time_boot_ms`, GPS at the arrival of the fix on the autopilot's clock);
the encoders' companion-clock stamps are moved onto it by the offset measured when the latest
ATTITUDE arrived. In SITL both clocks are the simulator's and the offset is zero.

The filter is made when the reference (home) is known and made again if home moves.

What the runtime steers by: the filter's position and yaw with their corrections fed in over
`output.time_constant_s`, its speed as it is (`companion.estimation.output`: EKF3's output
predictor, so a 5 Hz GPS correction is a ramp, not a step, for L1), while the
NAMED_VALUE_FLOAT carry the filter's own. `NavState.valid`: the filter's position, once its
uncertainty has
first fallen below `health.start_horizontal_sigma_m` (the rover does not set off on the first
few fixes), and while it stays below `health.max_horizontal_sigma_m`. Above that bound (a long
GPS outage) the rover holds and says why; when the position is fit again it carries on only as
the link failsafe's recovery rules say (`behaviour.position_hold_step`). With a MAVLink
connection it tells the GCS: STATUSTEXT for the hold, the start and GPS state changes, and the
state, σ and innovation test ratios as NAMED_VALUE_FLOAT at `health.signal_rate_hz`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    GpsInput,
    ImuInput,
    OdometryInput,
    TickInputs,
    run_tick,
)
from companion.estimation.output import OutputState, output_start, output_step
from companion.estimation.status import EstimatorStatus, GpsState
from companion.frames import GeoPoint
from companion.gcs.status import Announcer, SignalSender
from companion.geometry import Wheel
from companion.link.modes import Mode
from companion.link.telemetry import Telemetry
from companion.params.wiring import Actuator, ActuatorKind
from companion.runtime.behaviour import PositionHold, position_hold_step
from companion.runtime.nav import NavState, attitude_only
from companion.wire_units import deg_from_degE7, m_from_mm, mps_from_cmps, rad_from_cdeg

__all__ = ["EkfSource"]

log = logging.getLogger(__name__)

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_INFO = 6


class EkfSource:
    """`mav` (the autopilot link's pymavlink `MAVLink` object) carries the STATUSTEXT and
    NAMED_VALUE_FLOAT; without it they are only logged. `resume_on_recovery` is the
    companion's `failsafe.resume_on_recovery`, read each tick."""

    def __init__(
        self,
        params: EstimationParams,
        wheel_radius_m: float,
        mav: Any | None = None,
        resume_on_recovery: Callable[[], bool] = lambda: False,
    ) -> None:
        self._params = params
        self._radius_m = wheel_radius_m
        self._announcer = Announcer(mav) if mav is not None else None
        self._signals = SignalSender(mav, params.health.signal_rate_hz) if mav else None
        self._resume = resume_on_recovery
        self.hold = PositionHold()
        self.started = False  # the uncertainty has fallen below the start bound once
        self._gps_state: GpsState | None = None
        self._estimator: Estimator | None = None
        self._output: OutputState | None = None  # what the controllers read (output.py)
        self._reference: GeoPoint | None = None
        self._imu: list[ImuInput] = []
        self._attitude: list[AttitudeInput] = []
        self._gps: list[GpsInput] = []
        self._offset_s = 0.0  # autopilot time − companion time
        self.last_status: Any = None

    def observe(self, msg: Any, now_s: float) -> None:
        """Take one message from the autopilot (component 1)."""
        if msg.get_srcComponent() != 1:
            return
        kind = msg.get_type()
        if kind == "HIGHRES_IMU":
            self._imu.append(
                ImuInput(
                    msg.time_usec / 1e6,
                    (float(msg.xacc), float(msg.yacc), float(msg.zacc)),
                    (float(msg.xgyro), float(msg.ygyro), float(msg.zgyro)),
                )
            )
        elif kind == "ATTITUDE":
            t_s = msg.time_boot_ms / 1000.0
            self._offset_s = t_s - now_s
            self._attitude.append(
                AttitudeInput(t_s, float(msg.roll), float(msg.pitch), float(msg.yaw))
            )
        elif kind == "GPS_RAW_INT":
            self._gps.append(self._gps_input(msg, now_s + self._offset_s))

    @staticmethod
    def _gps_input(msg: Any, t_s: float) -> GpsInput:
        vel = None
        if msg.vel != 65535 and msg.cog != 65535:  # UINT16_MAX: unknown
            speed, course = mps_from_cmps(msg.vel), rad_from_cdeg(msg.cog)
            vel = (speed * math.cos(course), speed * math.sin(course), 0.0)
        h_acc_mm = getattr(msg, "h_acc", 0)
        v_acc_mms = getattr(msg, "vel_acc", 0)
        return GpsInput(
            t_s=t_s,
            lat_deg=deg_from_degE7(msg.lat),
            lon_deg=deg_from_degE7(msg.lon),
            alt_m=m_from_mm(msg.alt),
            fix_type=int(msg.fix_type),
            satellites=int(msg.satellites_visible),
            hdop=msg.eph / 100.0 if msg.eph != 65535 else 99.0,
            vel_ned_mps=vel,
            h_acc_m=m_from_mm(h_acc_mm) if h_acc_mm else None,
            vel_acc_mps=v_acc_mms / 1000.0 if v_acc_mms else None,
        )

    def _odometry(self, feedback: Mapping[Actuator, MotorFeedback]) -> list[OdometryInput]:
        left = [feedback.get(Actuator(ActuatorKind.WHEEL, w)) for w in Wheel if w.is_left]
        right = [feedback.get(Actuator(ActuatorKind.WHEEL, w)) for w in Wheel if not w.is_left]
        if any(f is None for f in left + right):
            return []
        l_fb = [f for f in left if f is not None]
        r_fb = [f for f in right if f is not None]
        t_s = max(f.t_s for f in l_fb + r_fb) + self._offset_s
        return [
            OdometryInput(
                t_s,
                self._radius_m * sum(f.speed_radps for f in l_fb) / len(l_fb),
                self._radius_m * sum(f.speed_radps for f in r_fb) / len(r_fb),
            )
        ]

    def nav(
        self,
        telemetry: Telemetry,
        reference: GeoPoint,
        t_s: float,
        feedback: Mapping[Actuator, MotorFeedback],
    ) -> NavState:
        if self._estimator is None or reference != self._reference:
            if self._estimator is not None:
                log.info("home moved: estimator restarted about %s", reference)
            self._estimator = Estimator(self._params, reference)
            self._output = None
            self._reference = reference
        inputs = TickInputs(
            tuple(self._imu), tuple(self._attitude), tuple(self._gps), self._odometry(feedback)
        )
        self._imu, self._attitude, self._gps = [], [], []
        status = run_tick(self._estimator, inputs)
        self.last_status = status
        self._tell(t_s, status, telemetry)
        att = telemetry.attitude
        if not status.aligned:
            # Roll and pitch (the suspension's) come from the autopilot's ATTITUDE anyway.
            return (
                attitude_only(t_s, att.euler, att.omega_frd_radps) if att else NavState(t_s, False)
            )
        # The controllers steer by the output predictor's state, not the filter's (output.py);
        # until they may, it waits at the filter's, so the rover sets off on the filter's state.
        valid = self.started and not self.hold.stopped
        if self._output is None or not valid:
            self._output = output_start(status)
        self._output, out = output_step(self._output, status, self._params.output)
        return NavState(
            t_s=t_s,
            valid=valid,
            north_m=out.north_m,
            east_m=out.east_m,
            yaw_rad=out.yaw_rad,
            vel_ne_mps=out.vel_ne_mps,
            yaw_rate_radps=status.yaw_rate_radps,
            roll_rad=att.euler.roll_rad if att else 0.0,
            pitch_rad=att.euler.pitch_rad if att else 0.0,
            attitude_valid=att is not None,
            roll_rate_radps=att.omega_frd_radps[0] if att else 0.0,
            pitch_rate_radps=att.omega_frd_radps[1] if att else 0.0,
        )

    def _tell(self, t_s: float, status: EstimatorStatus, telemetry: Telemetry) -> None:
        """Start gate, navigation failsafe and GPS state: decided, logged, told to the GCS."""
        if not status.aligned:
            return
        if self._signals is not None and self._signals.due(t_s):
            self._signals.send(t_s, status.named_values(), {})
        if not self.started and status.ready_to_start:
            self.started = True
            self._say(
                MAV_SEVERITY_INFO,
                f"EKF: position ready, sigma {status.horizontal_sigma_m:.2f} m",
            )
        if status.gps_state is not self._gps_state:
            if self._gps_state is not None:
                inn = {i.source: i for i in status.innovations}.get("gps_pos")
                ratio = f", test ratio {inn.test_ratio:.1f}" if inn is not None else ""
                severity = (
                    MAV_SEVERITY_INFO if status.gps_state is GpsState.OK else MAV_SEVERITY_WARNING
                )
                self._say(severity, f"EKF: GPS {status.gps_state.value}{ratio}")
            self._gps_state = status.gps_state
        if not self.started:
            return  # the start gate holds the rover: the failsafe has nothing to add yet
        armed = bool(telemetry.status and telemetry.status.armed)
        mode = telemetry.status.mode.mode if telemetry.status else Mode.OTHER
        self.hold, said = position_hold_step(
            self.hold, status.position_ok, status.reason, armed, mode, self._resume()
        )
        if said is not None:
            self._say(MAV_SEVERITY_CRITICAL if self.hold.holding else MAV_SEVERITY_WARNING, said)

    def _say(self, severity: int, text: str) -> None:
        if self._announcer is not None:
            self._announcer.say(severity, text)  # logs it too
        else:
            log.log(logging.WARNING if severity <= MAV_SEVERITY_WARNING else logging.INFO, text)
