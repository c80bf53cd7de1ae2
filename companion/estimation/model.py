"""The estimator's state, process model and measurement models: pure functions of arrays.

State (NED about home, yaw clockwise from north, SI):

    x = [north_m, east_m, yaw_rad, speed_mps, gyro_bias_radps, accel_bias_mps2,
         gps_bias_north_m, gps_bias_east_m, odometry_scale_error, heading_bias_rad]

A skid-steer rover moves along its body x axis (the small sideways slide of a turn enters as
process noise), so one forward speed replaces a 2-D velocity. The yaw-rate bias is the z gyro's;
the accelerometer bias is the x axis'. The GPS's slowly drifting error is carried as a
first-order Gauss-Markov state: it cannot be told apart from position by GPS alone, but
carrying it keeps the position covariance honest (the filter never claims to know the position
better than the receiver's drift allows), which is what keeps NEES in its χ² band. The
odometry scale error k is what the slip estimate gets wrong on a given soil: the encoders,
corrected by the traction layer's slip, read v·(1 + k); GPS makes it observable while driving,
and it is what keeps dead reckoning on sand honest through an outage.

Process (Euler step of dt at IMU rate; tilt from the autopilot's attitude):

    yaw rate r = (ω_y sin φ + (ω_z - b_g) cos φ) / cos θ     (Z-Y-X Euler kinematics)
    a = f_x - g sin θ - b_a                                  (specific force minus gravity)
    N += v cos θ cos ψ dt,  E += v cos θ sin ψ dt,  ψ += r dt,  v += a dt
    β_GPS *= exp(-dt/τ),  b_h *= exp(-dt/τ_h)

The autopilot's yaw is the output of its own filter (compass, GPS course): its error b_h is
slow, a second Gauss-Markov state, so fusing it pins the heading's changes (the gyro bias)
without claiming the absolute heading better than the autopilot knows it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from companion.estimation.params import EstimationParams
from companion.frames import wrap_pi
from companion.wire_units import G_MPS2

__all__ = [
    "DIM_X",
    "OUTPUT_STATES",
    "ProcessInput",
    "S",
    "gps_position_h",
    "gps_position_jacobian",
    "gps_velocity_h",
    "gps_velocity_jacobian",
    "heading_h",
    "heading_jacobian",
    "lateral_noise",
    "odometry_h",
    "odometry_jacobian",
    "process",
    "process_jacobian",
    "process_noise",
    "residual_angle",
    "yaw_rate_radps",
]


class S(IntEnum):
    """State index."""

    NORTH = 0
    EAST = 1
    YAW = 2
    SPEED = 3
    GYRO_BIAS = 4
    ACCEL_BIAS = 5
    GPS_BIAS_N = 6
    GPS_BIAS_E = 7
    ODO_SCALE = 8
    HEADING_BIAS = 9


DIM_X = len(S)
# The states the controllers read, in `EstimatorStatus.corrections` order (output.py).
OUTPUT_STATES = (S.NORTH, S.EAST, S.YAW)


@dataclass(frozen=True)
class ProcessInput:
    gyro_y_radps: float
    gyro_z_radps: float
    accel_x_mps2: float
    roll_rad: float
    pitch_rad: float


def yaw_rate_radps(x: np.ndarray, u: ProcessInput) -> float:
    """ψ̇ from the bias-corrected gyro through the Z-Y-X Euler kinematics."""
    cr, sr = math.cos(u.roll_rad), math.sin(u.roll_rad)
    return float(
        (u.gyro_y_radps * sr + (u.gyro_z_radps - x[S.GYRO_BIAS]) * cr) / math.cos(u.pitch_rad)
    )


def process(x: np.ndarray, u: ProcessInput, params: EstimationParams, dt_s: float) -> np.ndarray:
    cp, sp = math.cos(u.pitch_rad), math.sin(u.pitch_rad)
    yaw, speed = x[S.YAW], x[S.SPEED]
    rate = yaw_rate_radps(x, u)
    accel = u.accel_x_mps2 - G_MPS2 * sp - x[S.ACCEL_BIAS]
    phi = math.exp(-dt_s / params.gps.bias_time_constant_s)
    out = x.copy()
    out[S.NORTH] += speed * cp * math.cos(yaw) * dt_s
    out[S.EAST] += speed * cp * math.sin(yaw) * dt_s
    out[S.YAW] = wrap_pi(yaw + rate * dt_s)
    out[S.SPEED] += accel * dt_s
    out[S.GPS_BIAS_N] *= phi
    out[S.GPS_BIAS_E] *= phi
    out[S.HEADING_BIAS] *= math.exp(-dt_s / params.heading.bias_time_constant_s)
    return out


def process_jacobian(
    x: np.ndarray, u: ProcessInput, params: EstimationParams, dt_s: float
) -> np.ndarray:
    cp = math.cos(u.pitch_rad)
    yaw, speed = x[S.YAW], x[S.SPEED]
    F = np.eye(DIM_X)
    F[S.NORTH, S.YAW] = -speed * cp * math.sin(yaw) * dt_s
    F[S.NORTH, S.SPEED] = cp * math.cos(yaw) * dt_s
    F[S.EAST, S.YAW] = speed * cp * math.cos(yaw) * dt_s
    F[S.EAST, S.SPEED] = cp * math.sin(yaw) * dt_s
    F[S.YAW, S.GYRO_BIAS] = -math.cos(u.roll_rad) / cp * dt_s
    F[S.SPEED, S.ACCEL_BIAS] = -dt_s
    phi = math.exp(-dt_s / params.gps.bias_time_constant_s)
    F[S.GPS_BIAS_N, S.GPS_BIAS_N] = phi
    F[S.GPS_BIAS_E, S.GPS_BIAS_E] = phi
    F[S.HEADING_BIAS, S.HEADING_BIAS] = math.exp(-dt_s / params.heading.bias_time_constant_s)
    return F


def lateral_noise(params: EstimationParams, yaw_rate: float) -> float:
    """Spectral density of the sideways slide: small driving straight, growing in a turn
    (the instantaneous centre of rotation moves along the body x axis, v_y = -x_ICR·ω, SPEC §3)."""
    p = params.process
    return p.lateral_speed_noise + p.lateral_turn_noise * abs(yaw_rate)


def process_noise(
    x: np.ndarray, params: EstimationParams, dt_s: float, yaw_rate: float = 0.0
) -> np.ndarray:
    """Q for one step: spectral densities × dt; the sideways slide along the body y axis."""
    p = params.process
    Q = np.zeros((DIM_X, DIM_X))
    Q[S.YAW, S.YAW] = p.gyro_noise**2 * dt_s
    Q[S.SPEED, S.SPEED] = p.accel_noise**2 * dt_s
    Q[S.GYRO_BIAS, S.GYRO_BIAS] = p.gyro_bias_walk**2 * dt_s
    Q[S.ACCEL_BIAS, S.ACCEL_BIAS] = p.accel_bias_walk**2 * dt_s
    lateral = np.array([-math.sin(x[S.YAW]), math.cos(x[S.YAW])])  # body y in NED
    Q[0:2, 0:2] = np.outer(lateral, lateral) * lateral_noise(params, yaw_rate) ** 2 * dt_s
    phi = math.exp(-dt_s / params.gps.bias_time_constant_s)
    gm = params.gps.bias_sigma_m**2 * (1.0 - phi * phi)  # keeps the bias variance stationary
    Q[S.GPS_BIAS_N, S.GPS_BIAS_N] = gm
    Q[S.GPS_BIAS_E, S.GPS_BIAS_E] = gm
    Q[S.ODO_SCALE, S.ODO_SCALE] = p.odometry_scale_walk**2 * dt_s
    phi_h = math.exp(-dt_s / params.heading.bias_time_constant_s)
    Q[S.HEADING_BIAS, S.HEADING_BIAS] = params.heading.noise_rad**2 * (1.0 - phi_h * phi_h)
    return Q


# --- measurements -----------------------------------------------------------------------------


def gps_position_h(x: np.ndarray) -> np.ndarray:
    """The receiver reports the position plus its drifting error."""
    return np.array([x[S.NORTH] + x[S.GPS_BIAS_N], x[S.EAST] + x[S.GPS_BIAS_E]])


def gps_position_jacobian(x: np.ndarray) -> np.ndarray:
    H = np.zeros((2, DIM_X))
    H[0, S.NORTH] = H[0, S.GPS_BIAS_N] = 1.0
    H[1, S.EAST] = H[1, S.GPS_BIAS_E] = 1.0
    return H


def gps_velocity_h(x: np.ndarray) -> np.ndarray:
    yaw, speed = x[S.YAW], x[S.SPEED]
    return np.array([speed * math.cos(yaw), speed * math.sin(yaw)])


def gps_velocity_jacobian(x: np.ndarray) -> np.ndarray:
    yaw, speed = x[S.YAW], x[S.SPEED]
    H = np.zeros((2, DIM_X))
    H[0, S.YAW] = -speed * math.sin(yaw)
    H[0, S.SPEED] = math.cos(yaw)
    H[1, S.YAW] = speed * math.cos(yaw)
    H[1, S.SPEED] = math.sin(yaw)
    return H


def heading_h(x: np.ndarray) -> np.ndarray:
    """The autopilot reports the heading plus its slowly varying error."""
    return np.array([wrap_pi(float(x[S.YAW] + x[S.HEADING_BIAS]))])


def heading_jacobian(x: np.ndarray) -> np.ndarray:
    H = np.zeros((1, DIM_X))
    H[0, S.YAW] = H[0, S.HEADING_BIAS] = 1.0
    return H


def odometry_h(x: np.ndarray) -> np.ndarray:
    """Slip-corrected encoder speed: v·(1 + k)."""
    return np.array([x[S.SPEED] * (1.0 + x[S.ODO_SCALE])])


def odometry_jacobian(x: np.ndarray) -> np.ndarray:
    H = np.zeros((1, DIM_X))
    H[0, S.SPEED] = 1.0 + x[S.ODO_SCALE]
    H[0, S.ODO_SCALE] = x[S.SPEED]
    return H


def residual_angle(z: np.ndarray, hx: np.ndarray) -> np.ndarray:
    """Innovation of an angle measurement, wrapped to (-π, π]."""
    return np.array([wrap_pi(float(a) - float(b)) for a, b in zip(z, hx, strict=True)])
