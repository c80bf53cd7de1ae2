"""The suspension and traction cores in the companion's drive pipeline (issue 7 wired in).

The pipeline is fed what the runtime gathers each tick (hip encoders, knee board, the state
source's attitude, the motion controller's side torques) and must give leg duties that hold
the chassis while armed, stopped included; zero leg duties when disarmed or in failsafe; the
traction split on the suspension's load estimate for the wheels; and no leg loop at all when
the backend has no leg motors.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from companion.control.motor_map import duty_for_torque
from companion.control.params import ControlParams
from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.geometry import Wheel
from companion.guidance.params import GuidanceParams
from companion.mission.goal import Goal, GoalKind
from companion.params import load_named, load_vehicle
from companion.params.wiring import Actuator, ActuatorKind
from companion.runtime.drive import DrivePipeline
from companion.runtime.nav import NavState
from companion.runtime.pipeline import ControlInputs
from companion.suspension import SuspensionParams
from companion.traction import TractionParams

DT_S = 0.02
BATTERY_V = 24.0
VEHICLE = load_vehicle()
HOLD = Goal(GoalKind.HOLD, None, None, 0.0, 0.5, True)
IDLE = Goal(GoalKind.IDLE, None, None, 0.0, 0.5, True)
DRIVE = Goal(GoalKind.DRIVE, (20.0, 0.0), (0.0, 0.0), 0.5, 0.5, True)


def _pipeline(legs: bool = True) -> DrivePipeline:
    guidance = load_named("tuning/guidance.yaml", GuidanceParams)
    control = load_named("tuning/control.yaml", ControlParams)
    suspension = load_named("tuning/suspension.yaml", SuspensionParams)
    traction = load_named("tuning/traction.yaml", TractionParams)
    return DrivePipeline(
        VEHICLE,
        lambda: guidance,
        lambda: control,
        BATTERY_V,
        (lambda: suspension) if legs else None,
        (lambda: traction) if legs else None,
    )


def _feedback(alpha_rad: dict[Wheel, float], t_s: float) -> dict[Actuator, MotorFeedback]:
    out = {}
    for w in Wheel:
        out[Actuator.wheel_motor(w)] = MotorFeedback(t_s, 0, 0, 0.0, 0.0, 0.0)
        out[Actuator.leg_motor(w)] = MotorFeedback(t_s, 0, 0, 0.0, alpha_rad[w], 0.0)
    return out


def _inputs(
    goal: Goal,
    t_s: float,
    *,
    legs_enabled: bool = True,
    pitch_rad: float = 0.0,
    knees: bool = True,
    alpha_rad: dict[Wheel, float] | None = None,
) -> ControlInputs:
    leg = VEHICLE.leg
    alpha = alpha_rad or {w: leg.alpha_nominal_rad for w in Wheel}
    nav = NavState(t_s, True, pitch_rad=pitch_rad, attitude_valid=True)
    beta = {w: leg.beta_nominal_rad for w in Wheel} if knees else None
    return ControlInputs(
        t_s,
        DT_S,
        nav,
        goal,
        goal.kind is not GoalKind.IDLE,
        _feedback(alpha, t_s),
        BATTERY_V,
        legs_enabled,
        beta,
        t_s,
    )


def _legs(duties: dict[Actuator, float]) -> dict[Wheel, float]:
    return {a.wheel: d for a, d in duties.items() if a.kind is ActuatorKind.LEG}


def test_armed_and_stopped_the_legs_hold_the_weight() -> None:
    p = _pipeline()
    out = p.step(_inputs(HOLD, 0.0))
    legs = _legs(dict(out.duties))
    assert not out.faults
    for w in Wheel:
        torque = out.signals[f"leg_torque_{int(w)}_nm"]
        # The weight feed-forward: tens of N m per hip at the nominal pose (thesis: about 30).
        assert 5.0 < abs(torque) < 80.0, (w, torque)
        assert legs[w] == pytest.approx(duty_for_torque(VEHICLE.leg_motor, torque, 0.0, BATTERY_V))
    # Stopped: the wheels get nothing, the legs still work.
    assert all(out.duties[Actuator.wheel_motor(w)] == pytest.approx(0.0, abs=1e-6) for w in Wheel)


def test_idle_but_armed_keeps_holding_and_disarmed_lets_go() -> None:
    p = _pipeline()
    held = p.step(_inputs(IDLE, 0.0))  # armed in a manual mode: the legs still hold
    assert all(abs(d) > 0.01 for d in _legs(dict(held.duties)).values())
    off = p.step(_inputs(IDLE, DT_S, legs_enabled=False))  # disarmed or failsafe
    assert all(d == 0.0 for d in off.duties.values())


def test_a_nose_down_pitch_is_levelled_by_the_legs() -> None:
    # Nose down (pitch < 0): the front hips push harder than at level, the rear ones less,
    # on both sides (the sign comes from the leg kinematics, not a hand-set table).
    level = _pipeline().step(_inputs(HOLD, 0.0)).signals
    tilted = _pipeline().step(_inputs(HOLD, 0.0, pitch_rad=math.radians(-3.0))).signals
    front = [w for w in Wheel if w.is_front]
    rear = [w for w in Wheel if not w.is_front]
    change = {
        w: tilted[f"leg_torque_{int(w)}_nm"] - level[f"leg_torque_{int(w)}_nm"] for w in Wheel
    }
    sign = {w: math.copysign(1.0, level[f"leg_torque_{int(w)}_nm"]) for w in Wheel}
    # Harder = more torque in the sense that carries the weight.
    assert all(change[w] * sign[w] > 0.5 for w in front), change
    assert all(change[w] * sign[w] < -0.5 for w in rear), change


def test_driving_splits_each_side_by_load_and_feeds_the_torques_back() -> None:
    p = _pipeline()
    # Rear hips opened: the rear wheels reach out and carry less of the weight.
    leg = VEHICLE.leg
    alpha = {w: leg.alpha_nominal_rad + (0.0 if w.is_front else math.radians(15.0)) for w in Wheel}
    out = None
    for k in range(10):
        out = p.step(_inputs(DRIVE, k * DT_S, alpha_rad=alpha))
    assert out is not None
    s = out.signals
    torque = {w: s[f"wheel_torque_{int(w)}_nm"] for w in Wheel}
    load = {w: s[f"load_{int(w)}_n"] for w in Wheel}
    assert s["torque_left_nm"] > 0.0
    for rear, front in ((Wheel.REAR_LEFT, Wheel.FRONT_LEFT), (Wheel.REAR_RIGHT, Wheel.FRONT_RIGHT)):
        assert load[rear] != pytest.approx(load[front], rel=0.05)
        # The more loaded wheel of the side gets the larger share (traction control on).
        assert (torque[front] > torque[rear]) == (load[front] > load[rear]), (torque, load)
    # The side's demand goes to its two wheels, less what their loads cannot carry (μ N r).
    side = torque[Wheel.REAR_LEFT] + torque[Wheel.FRONT_LEFT]
    assert 0.8 * s["torque_left_nm"] < side <= s["torque_left_nm"] + 1e-9


def test_without_leg_motors_the_suspension_is_skipped_cleanly() -> None:
    p = _pipeline(legs=False)  # the autopilot-outputs backend
    out = p.step(_inputs(DRIVE, 0.0, knees=False))
    assert not out.faults
    assert all(d == 0.0 for d in _legs(dict(out.duties)).values())
    wheels = {a.wheel: d for a, d in out.duties.items() if a.kind is ActuatorKind.WHEEL}
    # Equal split (contract 2): front and rear of a side get the same duty.
    assert wheels[Wheel.FRONT_LEFT] == pytest.approx(wheels[Wheel.REAR_LEFT])
    assert abs(wheels[Wheel.FRONT_LEFT]) > 0.0


def test_missing_knee_readings_stand_the_suspension_down_and_say_so() -> None:
    p = _pipeline()
    out = p.step(_inputs(HOLD, 0.0, knees=False))
    assert out.faults == ("no leg sensors: suspension off",)
    assert all(d == 0.0 for d in _legs(dict(out.duties)).values())


def test_without_wheel_encoders_the_duty_carries_the_commanded_spin() -> None:
    """The autopilot-outputs backend reads no wheel: a pivot from rest must not be given the
    duty of a wheel at rest (a few per cent, which stalls on sand) but that of the wheel speed
    the pivot asks for, with the PIDs' torque on top (eq. 3.6 on the commanded v and ω)."""
    p = _pipeline(legs=False)
    behind = Goal(GoalKind.DRIVE, (-20.0, 0.0), (0.0, 0.0), 0.5, 0.5, True)  # facing north
    at_rest = _inputs(behind, 0.0, knees=False)
    no_encoders = dataclasses.replace(at_rest, feedback={})
    out = p.step(no_encoders)
    v, w = out.signals["cmd_v_mps"], out.signals["cmd_w_radps"]
    assert abs(w) > 0.1  # a pivot
    r, c = VEHICLE.wheel.radius_m, VEHICLE.half_track_m
    motor = VEHICLE.wheel_motor
    for wheel in Wheel:
        spin = (v + c * w if wheel.is_left else v - c * w) / r
        torque = out.signals[f"wheel_torque_{int(wheel)}_nm"]
        duty = out.duties[Actuator.wheel_motor(wheel)]
        assert duty == pytest.approx(duty_for_torque(motor, torque, spin, BATTERY_V), abs=1e-12)
        assert abs(duty) > abs(duty_for_torque(motor, torque, 0.0, BATTERY_V)) + 0.05
    # With encoders the duty takes the wheels' own spin (here at rest): unchanged behaviour.
    p = _pipeline(legs=False)
    out = p.step(at_rest)
    for wheel in Wheel:
        torque = out.signals[f"wheel_torque_{int(wheel)}_nm"]
        duty = out.duties[Actuator.wheel_motor(wheel)]
        assert duty == pytest.approx(duty_for_torque(motor, torque, 0.0, BATTERY_V), abs=1e-12)
