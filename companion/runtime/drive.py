"""The control pipeline from the cores in the tree: guidance → motion → traction → duties; legs.

Per tick: the goal's leg goes to L1 guidance and the manoeuvre logic (`companion.guidance`),
its (v, ω) command to the speed and yaw-rate loops and the skid-steer mixer
(`companion.control.motion`); the side torques are split front/rear by the traction core on
the suspension's load estimate (`companion.runtime.chassis`; an equal split, contract 2, when
traction or the leg sensors are absent) and turned into RoboClaw duties by the inverse motor
map at each wheel's measured spin (`companion.control.motor_map`). A HOLD goal runs the STOP
manoeuvre at the current position so the rover brakes to rest; an IDLE goal commands zero.

The legs: whenever `legs_enabled` (armed, link alive) the suspension core holds attitude and
ride height from the hip encoders, the knee board and the state source's attitude, also while
the wheels are stopped; otherwise the leg duties are zero and the springs carry the chassis.
Without suspension parameters (the `autopilot-outputs` backend has no leg motors) the legs are
left alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from companion.control.motion import MotionController, MotionInputs
from companion.control.motor_map import wheel_duties
from companion.frames import Euler
from companion.geometry import Wheel
from companion.guidance.core import GuidanceCore, GuidanceInputs
from companion.mission.goal import GoalKind
from companion.params.vehicle import VehicleParams
from companion.params.wiring import Actuator
from companion.runtime.chassis import CHASSIS_SIGNALS, ChassisLoop
from companion.runtime.pipeline import ControlInputs, ControlOutput
from companion.suspension import SuspensionOutputs, SuspensionParams
from companion.traction import TractionParams

__all__ = ["DrivePipeline"]

# NAMED_VALUE_FLOAT name (≤ 10 characters) -> signal key, the key signals.
GCS_SIGNALS = {
    "ETA": "eta_rad",
    "XTRACK": "crosstrack_m",
    "DIST": "distance_to_end_m",
    "CMD_V": "cmd_v_mps",
    "CMD_W": "cmd_w_radps",
    "TQ_L": "torque_left_nm",
    "TQ_R": "torque_right_nm",
    "MANOEUVRE": "manoeuvre_index",
    **{f"TQ_LEG{int(w)}": f"leg_torque_{int(w)}_nm" for w in Wheel},
    "RIDE_H": "ride_height_m",
}


SIGNALS: tuple[str, ...] = (
    "eta_rad",
    "crosstrack_m",
    "distance_to_end_m",
    "l1_m",
    "cmd_v_mps",
    "cmd_w_radps",
    "torque_left_nm",
    "torque_right_nm",
    "manoeuvre_index",
    *CHASSIS_SIGNALS,
)


class DrivePipeline:
    signal_names: tuple[str, ...] = SIGNALS

    def __init__(
        self,
        vehicle: VehicleParams,
        guidance: Callable[[], Any],
        control: Callable[[], Any],
        nominal_battery_v: float,
        suspension: Callable[[], SuspensionParams] | None = None,
        traction: Callable[[], TractionParams] | None = None,
    ) -> None:
        self._vehicle = vehicle
        self._guidance_params = guidance
        self._control_params = control
        self._battery_v = nominal_battery_v
        self._guidance = GuidanceCore(guidance())
        self._motion = MotionController(control(), vehicle)
        self._chassis = ChassisLoop(vehicle, suspension, traction)
        self._legs_on = False
        self._wheel_actuators = tuple((w, Actuator.wheel_motor(w)) for w in Wheel)
        self._actuators = tuple(a for _, a in self._wheel_actuators) + tuple(
            Actuator.leg_motor(w) for w in Wheel
        )

    def reset(self) -> None:
        self._guidance.reset()
        self._motion.reset()

    def _zero(self) -> dict[Actuator, float]:
        return {a: 0.0 for a in self._actuators}

    def _legs(
        self, inputs: ControlInputs, battery_v: float, spin: dict[Wheel, float]
    ) -> tuple[SuspensionOutputs | None, dict[Actuator, float], tuple[str, ...]]:
        """The suspension's step and leg duties, or none (legs off, no sensors, no params)."""
        if not self._chassis.has_suspension:
            return None, {}, ()
        if not inputs.legs_enabled:
            if self._legs_on:
                self._chassis.reset()  # disarmed or failsafe: no integrator carried over
            self._legs_on = False
            return None, {}, ()
        self._legs_on = True
        nav = inputs.nav
        if not nav.attitude_valid:
            return None, {}, ("no attitude: suspension off",)
        out = self._chassis.suspension(
            Euler(nav.roll_rad, nav.pitch_rad, nav.yaw_rad),
            nav.omega_frd_radps,
            inputs.feedback,
            inputs.knee_beta_rad,
            inputs.knee_t_s,
            inputs.dt_s,
            spin,
        )
        if out is None:
            return None, {}, ("no leg sensors: suspension off",)
        return out, self._chassis.leg_duties(out, inputs.feedback, battery_v), ()

    def step(self, inputs: ControlInputs) -> ControlOutput:
        goal, nav = inputs.goal, inputs.nav
        battery = inputs.battery_v if inputs.battery_v > 0.0 else self._battery_v
        if goal.kind is GoalKind.IDLE or not nav.valid:
            self._chassis.stopped()
            spin = self._spin(inputs, nav.forward_speed_mps, nav.yaw_rate_radps)
            _, leg_duties, faults = self._legs(inputs, battery, spin)
            duties = self._zero()
            duties.update(leg_duties)
            return ControlOutput(duties, self._chassis.signals(), GCS_SIGNALS, faults=faults)
        # GCS edits replace the parameter instances: pick them up between ticks.
        self._guidance.params = self._guidance_params()
        self._motion.params = self._control_params()
        here = nav.position_ne_m
        end = goal.target_ned_m if goal.kind is GoalKind.DRIVE and goal.target_ned_m else here
        start = goal.origin_ned_m if goal.origin_ned_m is not None else here
        if goal.kind is GoalKind.HOLD:
            start, end = here, here
        g = self._guidance.update(
            GuidanceInputs(
                position_ne_m=here,
                yaw_rad=nav.yaw_rad,
                ground_velocity_ne_mps=nav.vel_ne_mps,
                yaw_rate_radps=nav.yaw_rate_radps,
                leg_start_ne_m=start,
                leg_end_ne_m=end,
                is_final=goal.stop_at_target or goal.kind is GoalKind.HOLD,
                speed_limit_mps=goal.speed_mps,
            ),
            inputs.dt_s,
        )
        m = self._motion.update(
            MotionInputs(
                speed_cmd_mps=g.speed_cmd_mps,
                yaw_rate_cmd_radps=g.yaw_rate_cmd_radps,
                speed_mps=nav.forward_speed_mps,
                yaw_rate_radps=nav.yaw_rate_radps,
                manoeuvre=g.manoeuvre,
            ),
            inputs.dt_s,
        )
        spin = self._spin(inputs, nav.forward_speed_mps, nav.yaw_rate_radps)
        # Wheels first, on the last tick's load estimate (low-passed in traction anyway), so
        # the suspension's drive-force feed-forward sees the torques of this very tick: a
        # step of wheel torque is met by the legs in the same tick, not one late.
        last = self._chassis.last if self._legs_on else None
        torque = self._chassis.wheel_torques(
            m.torques,
            last.loads if last is not None else None,
            spin,
            nav.forward_speed_mps,
            nav.yaw_rate_radps,
            inputs.dt_s,
        )
        _, leg_duties, faults = self._legs(inputs, battery, spin)
        # The duty's back-EMF term needs each wheel's spin. With no encoder (the autopilot-
        # outputs backend, a lost read) the body's motion is no measure of it: on sand a
        # pivoting wheel slips at several times the rate the chassis turns, and a duty built
        # on the chassis' rate stalls the pivot at a few per cent of torque. There the duty
        # takes the spin of the motion asked for (the speed feed-forward of a throttle), and
        # the PIDs' torque rides on it.
        drive_spin = self._spin(inputs, m.speed_cmd_mps, m.yaw_rate_cmd_radps)
        duties_by_wheel = wheel_duties(self._vehicle.wheel_motor, torque, drive_spin, battery)
        duties = self._zero()
        duties.update(leg_duties)
        for wheel, duty in duties_by_wheel.items():
            duties[Actuator.wheel_motor(wheel)] = duty
        signals = {
            "eta_rad": g.eta_rad,
            "crosstrack_m": g.crosstrack_m,
            "distance_to_end_m": g.distance_to_end_m,
            "l1_m": g.l1_m,
            "cmd_v_mps": m.speed_cmd_mps,
            "cmd_w_radps": m.yaw_rate_cmd_radps,
            "torque_left_nm": m.torques.left_nm,
            "torque_right_nm": m.torques.right_nm,
            "manoeuvre_index": float(list(type(g.manoeuvre)).index(g.manoeuvre)),
            **self._chassis.signals(),
        }
        return ControlOutput(
            duties,
            signals,
            GCS_SIGNALS,
            (m.speed_cmd_mps, m.yaw_rate_cmd_radps),
            manoeuvre=f"manoeuvre {g.manoeuvre.value}",
            faults=faults,
        )

    def _spin(
        self, inputs: ControlInputs, speed_mps: float, yaw_rate_radps: float
    ) -> dict[Wheel, float]:
        """Each wheel's spin: its encoder when there is one, else from the body's forward
        speed and yaw rate without slip (thesis eq. 3.6)."""
        spin: dict[Wheel, float] = {}
        r = self._vehicle.wheel.radius_m
        c = self._vehicle.half_track_m
        v, w = speed_mps, yaw_rate_radps
        for wheel, actuator in self._wheel_actuators:
            fb = inputs.feedback.get(actuator)
            if fb is not None and math.isfinite(fb.speed_radps):
                spin[wheel] = fb.speed_radps
            else:
                # FRD, ω clockwise-positive: the left side is the outer one in a right turn.
                spin[wheel] = (v + c * w if wheel.is_left else v - c * w) / r
        return spin
