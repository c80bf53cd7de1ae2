"""Active suspension core: pitch and roll PD, ride-height PID with the weight feed-forward.

`step(state, inputs, params, vehicle, dt_s) -> (state, outputs)`, pure: no I/O, no clock.
Inputs are the attitude and body rates (the autopilot's ATTITUDE, or the companion's estimate)
and the legs' joint angles and rates (hip encoders, knee potentiometers). Outputs are the four
hip torques (+ drives α up, at the gearbox output), the wheel-load estimate the traction core
uses, and a status record for the log.

A cascade, because a hip under a torque alone is not a stable support: over a wheel that
rolls, τ = −N·reach and the reach grows with α, so a leg that folds in a little needs less
torque and keeps folding. So:

- outer loops (thesis §4.2 / SPEC §7): pitch and roll hold 0 or a manoeuvre's tilt, the
  height loop the ride height; each outputs a correction of its chassis coordinate;
- mixing: a rigid chassis moves its corner above wheel i by H_i = z + x_i·θ − y_i·φ; each hip
  reaches its corner's change by turning ΔH_i / (∂H_i/∂α) from where it stands, with
  ∂H_i/∂α from the leg kinematics at the current pose, so the signs come from the geometry.
  The targets are set from the measured chassis each tick, so the loops close on attitude
  and ride height themselves; the fourth (warp) freedom of four legs is left to the terrain,
  the feed-forward keeping the loads at their even, equal-compliance share.
  The corner changes are allocated with priorities (pitch, roll, height, see
  `companion.suspension.mixing`) inside the hip joint range;
- inner loop: a stiff PD on each hip angle about its target, on top of the feed-forward that
  holds the leg's share of the weight at the current pose (the thesis' "about 30 N m",
  here from the load model) and the hip moment of the wheel's drive force.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from companion.frames import Euler
from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from companion.suspension.kinematics import (
    LegJacobians,
    LegState,
    gravity_torques_nm,
    pose_geometry,
    specific_force_at_rest_frd_mps2,
)
from companion.suspension.loads import (
    LoadEstimate,
    LoadInputs,
    _estimate,
    geometric_loads,
    travel_sign,
)
from companion.suspension.loops import PidGains, PidState, pid_step
from companion.suspension.mixing import allocate, leg_effectiveness
from companion.suspension.params import AttitudeLoopParams, SuspensionParams

__all__ = [
    "SuspensionInputs",
    "SuspensionOutputs",
    "SuspensionSetpoint",
    "SuspensionState",
    "SuspensionStatus",
    "leg_torque_limit_nm",
    "step",
]

Vec3 = tuple[float, float, float]
_WHEELS = tuple(Wheel)


@dataclass(frozen=True)
class SuspensionSetpoint:
    """A manoeuvre's chosen attitude and height; None keeps the parameter file's target."""

    pitch_rad: float | None = None
    roll_rad: float | None = None
    ride_height_m: float | None = None


@dataclass(frozen=True)
class SuspensionInputs:
    attitude: Euler
    omega_frd_radps: Vec3
    legs: Mapping[Wheel, LegState]
    setpoint: SuspensionSetpoint = field(default_factory=SuspensionSetpoint)
    specific_force_frd_mps2: Vec3 | None = None  # accelerometer, low-passed
    wheel_torque_nm: Mapping[Wheel, float] | None = None  # last commanded, + forward
    wheel_spin_radps: Mapping[Wheel, float] | None = None  # encoders, + rolling forward


@dataclass(frozen=True)
class SuspensionState:
    pitch: PidState = field(default_factory=PidState)
    roll: PidState = field(default_factory=PidState)
    height: PidState = field(default_factory=PidState)
    last_leg_torque_nm: Mapping[Wheel, float] | None = None
    # Loops the mixer could not fully serve last tick: their integrators hold (anti-windup).
    limited: tuple[bool, bool, bool] = (False, False, False)  # pitch, roll, height


@dataclass(frozen=True)
class SuspensionStatus:
    mode: str
    pitch_error_rad: float
    roll_error_rad: float
    ride_height_m: float
    height_error_m: float
    pitch_correction_rad: float  # loop outputs
    roll_correction_rad: float
    height_correction_m: float
    scales: dict[str, float]  # fraction of each loop's output the joint range allowed
    alpha_target_rad: dict[Wheel, float]  # hip targets of the inner loop
    feedforward_nm: dict[Wheel, float]  # weight (and drive-force) feed-forward per hip
    commanded_load_n: dict[Wheel, float]  # loads the feed-forward holds
    saturated: dict[Wheel, bool]  # hip at its torque limit


@dataclass(frozen=True)
class SuspensionOutputs:
    leg_torque_nm: dict[Wheel, float]
    loads: LoadEstimate
    status: SuspensionStatus


def leg_torque_limit_nm(params: SuspensionParams, vehicle: VehicleParams) -> float:
    """The tuning limit, capped by what the leg motor gives at the RoboClaw current limit."""
    m = vehicle.leg_motor
    stall = m.torque_constant_nm_per_a * m.current_limit_a * m.gear_ratio * m.efficiency
    return min(params.mixing.leg_torque_max_nm, stall)


def _attitude_gains(loop: AttitudeLoopParams) -> PidGains:
    return PidGains(
        kp=loop.kp, ki=loop.ki_per_s, kd=loop.kd_s, i_max=loop.i_max_rad, out_max=loop.out_max_rad
    )


def _euler_rates(attitude: Euler, omega_frd: Vec3) -> tuple[float, float]:
    """(roll rate, pitch rate) of Z-Y-X Euler angles from body rates."""
    p, q, r = omega_frd
    phi, theta = attitude.roll_rad, attitude.pitch_rad
    pitch_rate = q * math.cos(phi) - r * math.sin(phi)
    roll_rate = p + math.tan(theta) * (q * math.sin(phi) + r * math.cos(phi))
    return roll_rate, pitch_rate


def step(
    state: SuspensionState,
    inputs: SuspensionInputs,
    params: SuspensionParams,
    vehicle: VehicleParams,
    dt_s: float,
) -> tuple[SuspensionState, SuspensionOutputs]:
    legs = inputs.legs
    geo = pose_geometry(vehicle, legs)
    jacs = geo.jacobians
    plane = geo.plane
    n = plane.normal_frd
    t = geo.tangent_frd
    contacts = geo.contacts_frd_m
    com = geo.com_frd_m
    measured_s = params.loads.use_accelerometer and inputs.specific_force_frd_mps2 is not None

    loads, closure_n, hip_gravity = _estimate(
        vehicle,
        params.loads,
        LoadInputs(
            legs=legs,
            attitude=inputs.attitude,
            specific_force_frd_mps2=inputs.specific_force_frd_mps2,
            hip_torque_nm=state.last_leg_torque_nm,
            wheel_torque_nm=inputs.wheel_torque_nm,
            wheel_spin_radps=inputs.wheel_spin_radps,
        ),
        geo,
    )

    # Weight feed-forward: each hip's statics at the current pose for its share of the load
    # (SPEC §5, hip row of Jᵀf = τ + w_s): τ = −(J_α·n) N − (J_α·t) F − w_s.
    # The estimate's closure is `geometric_loads` whenever it balanced gravity alone.
    if measured_s:
        static = geometric_loads(vehicle, legs, inputs.attitude, geo)
        static_n = [static.normal_load_n[w] for w in _WHEELS]
    else:
        static_n = closure_n.tolist()
    base = static_n if params.height.weight_feedforward else [0.0] * 4
    # Python floats for the per-wheel 3-vector algebra: numpy's per-call cost would dwarf
    # it. A point p on the leg moves with α as x_sign·(p_z − h_z, 0, −(p_x − h_x))
    # (LegJacobians.d_dalpha), so n's y component never enters; nor does the tangent's,
    # which is zero (t = n × ŷ).
    n0, n2 = float(n[0]), float(n[2])
    t0, t2 = float(t[0]), float(t[2])
    if hip_gravity is None:  # the estimate had no measurement rows, which need it
        s = (
            np.array(inputs.specific_force_frd_mps2)
            if measured_s
            else np.array(specific_force_at_rest_frd_mps2(inputs.attitude))
        )
        hip_gravity = [gravity_torques_nm(vehicle, jacs[w], -s)[0] for w in _WHEELS]
    feedforward = [0.0] * 4
    wheel_torque = inputs.wheel_torque_nm if params.mixing.traction_feedforward else None
    for i, w in enumerate(_WHEELS):
        jac = jacs[w]
        xs = jac.x_sign
        hx, hz = float(jac.hip_m[0]), float(jac.hip_m[2])
        px, pz = float(contacts[w][0]), float(contacts[w][2])
        ja0, ja2 = xs * (pz - hz), -xs * (px - hx)  # J_α at the contact
        drive_n = 0.0
        if wheel_torque is not None:
            # What the contact can push back with (companion.suspension.loads): beyond it the
            # wheel spins up and the leg feels no more than μ N. N from the geometry alone:
            # from the estimate, whose hip rows see this feed-forward, the two would feed
            # each other on the wheels traction control loads most.
            grip_n = params.loads.friction_coefficient * max(0.0, static_n[i])
            drive_n = wheel_torque[w] / vehicle.wheel.radius_m
            drive_n = max(-grip_n, min(grip_n, drive_n))
        feedforward[i] = (
            -(ja0 * n0 + ja2 * n2) * base[i] - (ja0 * t0 + ja2 * t2) * drive_n - hip_gravity[i]
        )
        if wheel_torque is not None:
            # The compaction resistance through the axle (companion.suspension.loads).
            g = travel_sign(
                params.loads,
                vehicle.wheel.radius_m,
                None if inputs.wheel_spin_radps is None else inputs.wheel_spin_radps[w],
                wheel_torque[w],
                static_n[i],
            )
            resist_n = -params.loads.rolling_resistance * static_n[i] * g
            cx, cz = float(jac.centre_m[0]), float(jac.centre_m[2])
            feedforward[i] -= (xs * (cz - hz) * t0 - xs * (cx - hx) * t2) * resist_n

    sp = inputs.setpoint
    pitch_sp = params.pitch.target_rad if sp.pitch_rad is None else sp.pitch_rad
    roll_sp = params.roll.target_rad if sp.roll_rad is None else sp.roll_rad
    height_sp = params.height.target_m if sp.ride_height_m is None else sp.ride_height_m
    roll_rate, pitch_rate = _euler_rates(inputs.attitude, inputs.omega_frd_radps)
    centre_rate_x, centre_rate_z = _mean_centre_rate(jacs, legs)
    height_rate = -(n0 * centre_rate_x + n2 * centre_rate_z)
    e_pitch = pitch_sp - inputs.attitude.pitch_rad
    e_roll = roll_sp - inputs.attitude.roll_rad
    e_height = height_sp - plane.ride_height_m
    limit = leg_torque_limit_nm(params, vehicle)
    joint = params.joint

    if params.mode == "hold":
        new_pitch, new_roll, new_height = state.pitch, state.roll, state.height
        u_pitch = u_roll = u_height = 0.0
        targets = [joint.alpha_rad] * 4
        scales: dict[str, float] = {}
    else:
        h = params.height
        new_pitch, u_pitch = pid_step(
            state.pitch, e_pitch, pitch_rate, _attitude_gains(params.pitch), dt_s, state.limited[0]
        )
        new_roll, u_roll = pid_step(
            state.roll, e_roll, roll_rate, _attitude_gains(params.roll), dt_s, state.limited[1]
        )
        height_gains = PidGains(h.kp, h.ki_per_s, h.kd_s, h.i_max_m, h.out_max_m)
        new_height, u_height = pid_step(
            state.height, e_height, height_rate, height_gains, dt_s, state.limited[2]
        )
        # Corner heights through the leg kinematics at this pose (companion.suspension.mixing).
        eff = leg_effectiveness(jacs, contacts, com, n, {w: legs[w].alpha_rad for w in _WHEELS})
        wanted = {
            "pitch": np.array([0.0, u_pitch, 0.0]),
            "roll": np.array([0.0, 0.0, u_roll]),
            "height": np.array([u_height, 0.0, 0.0]),
        }
        order = params.mixing.priority.split("_")
        margin = params.mixing.alpha_margin_rad
        result = allocate(
            eff,
            np.zeros(4),
            [wanted[name] for name in order],
            vehicle.leg.alpha_min_rad + margin,
            vehicle.leg.alpha_max_rad - margin,
        )
        targets = result.torques_nm.tolist()
        scales = {name: result.scales[k + 1] for k, name in enumerate(order)}

    torques = []
    saturated = []
    for i, w in enumerate(_WHEELS):
        leg = legs[w]
        tq = feedforward[i] + (
            joint.kp_nm_per_rad * (targets[i] - leg.alpha_rad)
            - joint.kd_nms_per_rad * leg.alpha_rate_radps
        )
        saturated.append(abs(tq) >= limit)
        torques.append(max(-limit, min(limit, tq)))
    # A saturated leg cannot follow: hold every loop's integrator, as for a joint-range limit.
    any_sat = any(saturated)
    new_state = SuspensionState(
        pitch=new_pitch,
        roll=new_roll,
        height=new_height,
        last_leg_torque_nm=_by_wheel(torques),
        limited=(
            any_sat or scales.get("pitch", 1.0) < 1.0,
            any_sat or scales.get("roll", 1.0) < 1.0,
            any_sat or scales.get("height", 1.0) < 1.0,
        ),
    )
    status = SuspensionStatus(
        mode=params.mode,
        pitch_error_rad=e_pitch,
        roll_error_rad=e_roll,
        ride_height_m=plane.ride_height_m,
        height_error_m=e_height,
        pitch_correction_rad=u_pitch,
        roll_correction_rad=u_roll,
        height_correction_m=u_height,
        scales=scales,
        alpha_target_rad=_by_wheel(targets),
        feedforward_nm=_by_wheel(feedforward),
        commanded_load_n=_by_wheel(base),
        saturated=dict(zip(_WHEELS, saturated, strict=True)),
    )
    return new_state, SuspensionOutputs(_by_wheel(torques), loads, status)


def _by_wheel(values: Sequence[float]) -> dict[Wheel, float]:
    return {w: float(values[i]) for i, w in enumerate(_WHEELS)}


def _mean_centre_rate(
    jacs: Mapping[Wheel, LegJacobians], legs: Mapping[Wheel, LegState]
) -> tuple[float, float]:
    """The x and z components of the wheel centres' mean velocity in the body, from the joint
    rates: ċ = J_α(c) α̇ + J_β(c) β̇, J_β about the knee with the opposite sign
    (`LegJacobians.d_dalpha`, `d_dbeta`, in floats). The y component is zero: the legs turn
    about ŷ."""
    total_x = total_z = 0.0
    for w in _WHEELS:
        jac, leg = jacs[w], legs[w]
        xs = jac.x_sign
        a_rate, b_rate = leg.alpha_rate_radps, leg.beta_rate_radps
        cx, hx, kx = float(jac.centre_m[0]), float(jac.hip_m[0]), float(jac.knee_m[0])
        cz, hz, kz = float(jac.centre_m[2]), float(jac.hip_m[2]), float(jac.knee_m[2])
        total_x += xs * (cz - hz) * a_rate - xs * (cz - kz) * b_rate
        total_z += -xs * (cx - hx) * a_rate + xs * (cx - kx) * b_rate
    return total_x / 4.0, total_z / 4.0
