"""The chassis loops of the 50 Hz tick: active suspension and traction split, between the wires.

Per tick (issue 7, engineer S's recipe, as `tests/test_suspension_sim.py` runs it on the plant):

1. the legs as measured: hip angle α and rate from the leg encoders (absolute through the
   wiring's homing zero), knee angle β from the knee-sensor board, its rate by difference;
2. `traction.step` on motion control's side torques with the suspension's load estimate of
   the last tick → four wheel torques;
3. `suspension.step` on the attitude and body rates of the state source and those wheel
   torques (the drive-force feed-forward and the wheel rows of the load balance) → four hip
   torques and the wheel-load estimate for the next tick's split;
4. the inverse motor map (contract 2) turns each torque into a duty at the joint's measured speed.

No I/O here: the runtime gathers the measurements and writes the duties.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

from companion.control.motor_map import duty_for_torque
from companion.control.skid import SideTorques, equal_split
from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.frames import Euler
from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from companion.params.wiring import Actuator
from companion.suspension import (
    LegState,
    LoadEstimate,
    SuspensionInputs,
    SuspensionOutputs,
    SuspensionParams,
    SuspensionState,
)
from companion.suspension import step as suspension_step
from companion.traction import TractionInputs, TractionParams, TractionState
from companion.traction import step as traction_step

__all__ = ["CHASSIS_SIGNALS", "ChassisLoop", "LegMeasurement", "measure_legs"]

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


class _WheelSignals(NamedTuple):
    """One corner's signal names."""

    wheel_torque: str
    alpha: str
    beta: str
    leg_torque: str
    load: str


_WHEELS = tuple(Wheel)
# Per wheel its signal names, made once.
_NAMES = {
    w: _WheelSignals(
        f"wheel_torque_{int(w)}_nm",
        f"alpha_{int(w)}_rad",
        f"beta_{int(w)}_rad",
        f"leg_torque_{int(w)}_nm",
        f"load_{int(w)}_n",
    )
    for w in _WHEELS
}

# Run-log columns of the chassis loops (SI, units in the names).
CHASSIS_SIGNALS: tuple[str, ...] = (
    *(_NAMES[w].leg_torque for w in _WHEELS),
    *(_NAMES[w].wheel_torque for w in _WHEELS),
    *(_NAMES[w].load for w in _WHEELS),
    *(_NAMES[w].alpha for w in _WHEELS),
    *(_NAMES[w].beta for w in _WHEELS),
    "ride_height_m",
    "pitch_error_rad",
    "roll_error_rad",
)


@dataclass(frozen=True)
class LegMeasurement:
    t_s: float
    legs: dict[Wheel, LegState]


def measure_legs(
    feedback: Mapping[Actuator, MotorFeedback],
    knee_beta_rad: Mapping[Wheel, float] | None,
    knee_t_s: float,
    previous: LegMeasurement | None,
) -> LegMeasurement | None:
    """The four legs' joint state, or None when a hip encoder or the knee board is missing."""
    if knee_beta_rad is None:
        return None
    legs: dict[Wheel, LegState] = {}
    for wheel in Wheel:
        hip = feedback.get(Actuator.leg_motor(wheel))
        beta = knee_beta_rad.get(wheel)
        if hip is None or beta is None or not math.isfinite(hip.angle_rad + beta):
            return None
        # The pots give angle only: β̇ by difference over the tick (0 on the first one).
        beta_rate = 0.0
        if previous is not None and knee_t_s > previous.t_s:
            beta_rate = (beta - previous.legs[wheel].beta_rad) / (knee_t_s - previous.t_s)
        legs[wheel] = LegState(hip.angle_rad, beta, hip.speed_radps, beta_rate)
    return LegMeasurement(knee_t_s, legs)


class ChassisLoop:
    """Suspension and traction cores with their state, for one rover."""

    def __init__(
        self,
        vehicle: VehicleParams,
        suspension: Callable[[], SuspensionParams] | None,
        traction: Callable[[], TractionParams] | None,
    ) -> None:
        self._vehicle = vehicle
        self._suspension_params = suspension
        self._traction_params = traction
        self._s_state = SuspensionState()
        self._t_state = TractionState()
        self._wheel_torque: dict[Wheel, float] = {w: 0.0 for w in Wheel}
        self._legs: LegMeasurement | None = None
        self.last: SuspensionOutputs | None = None

    @property
    def has_suspension(self) -> bool:
        return self._suspension_params is not None

    def reset(self) -> None:
        """Forget the loops' integrators and the last torques (disarm, failsafe)."""
        self._s_state = SuspensionState()
        self._t_state = TractionState()
        self._wheel_torque = {w: 0.0 for w in Wheel}
        self.last = None

    def suspension(
        self,
        attitude: Euler,
        omega_frd_radps: Vec3,
        feedback: Mapping[Actuator, MotorFeedback],
        knee_beta_rad: Mapping[Wheel, float] | None,
        knee_t_s: float,
        dt_s: float,
        wheel_spin_radps: Mapping[Wheel, float] | None = None,
    ) -> SuspensionOutputs | None:
        """Hip torques and wheel loads for this tick; None without params or leg sensors.

        `wheel_spin_radps` (the encoders) tells the load estimate which way each wheel rolls,
        so the rolling resistance through its axle gets its sign.
        """
        self._legs = measure_legs(feedback, knee_beta_rad, knee_t_s, self._legs)
        if self._suspension_params is None or self._legs is None:
            self.last = None
            return None
        inputs = SuspensionInputs(
            attitude,
            omega_frd_radps,
            self._legs.legs,
            wheel_torque_nm=dict(self._wheel_torque),
            wheel_spin_radps=wheel_spin_radps,
        )
        self._s_state, out = suspension_step(
            self._s_state, inputs, self._suspension_params(), self._vehicle, dt_s
        )
        self.last = out
        return out

    def wheel_torques(
        self,
        side: SideTorques,
        loads: LoadEstimate | None,
        spin_radps: Mapping[Wheel, float],
        speed_mps: float,
        yaw_rate_radps: float,
        dt_s: float,
    ) -> dict[Wheel, float]:
        """Each side split by load (traction control), or equally without loads or params."""
        if self._traction_params is None or loads is None:
            torque = equal_split(side)
        else:
            self._t_state, out = traction_step(
                self._t_state,
                TractionInputs(side, loads.normal_load_n, spin_radps, speed_mps, yaw_rate_radps),
                self._traction_params(),
                self._vehicle,
                dt_s,
            )
            torque = out.wheel_torque_nm
        self._wheel_torque = dict(torque)
        return dict(torque)

    def stopped(self) -> None:
        """No wheel torque this tick (idle): the next suspension step must not expect any."""
        self._wheel_torque = {w: 0.0 for w in Wheel}

    def leg_duties(
        self, out: SuspensionOutputs, feedback: Mapping[Actuator, MotorFeedback], battery_v: float
    ) -> dict[Actuator, float]:
        """The hip torques as leg-motor duties at each hip's measured speed (contract 2)."""
        motor = self._vehicle.leg_motor
        duties: dict[Actuator, float] = {}
        for wheel, torque in out.leg_torque_nm.items():
            actuator = Actuator.leg_motor(wheel)
            fb = feedback.get(actuator)
            speed = fb.speed_radps if fb is not None else 0.0
            duties[actuator] = duty_for_torque(motor, torque, speed, battery_v)
        return duties

    def signals(self) -> dict[str, float]:
        out: dict[str, float] = {
            _NAMES[w].wheel_torque: self._wheel_torque[w]
            for w in _WHEELS
            if w in self._wheel_torque
        }
        if self._legs is not None:
            for w, leg in self._legs.legs.items():
                names = _NAMES[w]
                out[names.alpha] = leg.alpha_rad
                out[names.beta] = leg.beta_rad
        if self.last is not None:
            torque, loads = self.last.leg_torque_nm, self.last.loads.normal_load_n
            for w in _WHEELS:
                names = _NAMES[w]
                out[names.leg_torque] = torque[w]
                out[names.load] = loads[w]
            out["ride_height_m"] = self.last.status.ride_height_m
            out["pitch_error_rad"] = self.last.status.pitch_error_rad
            out["roll_error_rad"] = self.last.status.roll_error_rad
        return out
