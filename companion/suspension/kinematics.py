"""Leg kinematics the suspension needs beyond `companion.geometry`: Jacobians, contacts, ground.

Frames and conventions as `companion.geometry` and `companion.params.vehicle` state them: body
FRD about the chassis reference point; α (hip) from the downward vertical, positive outward;
β (knee) between the links, growing as the knee folds. A leg lies in a vertical body x-z plane,
so both of its joints turn about the body y axis:

- α turns the whole leg about the hip with axis `x_sign · ŷ` (outward is +y rotation for the
  front legs, which takes "down" to "forward", and -y for the mirrored rear legs);
- β turns the lower link (and the wheel) about the knee with axis `-x_sign · ŷ`, because the
  lower link points at α − β from the vertical.

A joint torque is positive when it drives its angle up. With axis `u = s·ŷ` the velocity of a
point p carried by the joint is `u × (p − pivot) = s·(r_z, 0, −r_x)`; the same vector is the
Jacobian row that turns a force at p into a joint torque (virtual work, SPEC §5: Jᵀf = τ).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from companion.frames import Euler
from companion.geometry import Wheel, knee_frd_m, wheel_centre_from_knee_frd_m
from companion.params.vehicle import VehicleParams
from companion.wire_units import G_MPS2

__all__ = [
    "GroundPlane",
    "LegJacobians",
    "LegState",
    "PoseGeometry",
    "contact_point_frd_m",
    "gravity_torques_nm",
    "ground_plane",
    "ground_tangent_frd",
    "hip_point_frd_m",
    "knee_spring_torque_nm",
    "leg_jacobians",
    "pose_geometry",
    "specific_force_at_rest_frd_mps2",
    "total_com_frd_m",
]

Vec3 = tuple[float, float, float]

_WHEELS = tuple(Wheel)  # iterating the enum class itself costs a generator per loop
_X_SIGN = {w: w.x_sign for w in _WHEELS}  # a property call chain per use otherwise
# The ground fit's normal equations are solved in closed form unless the centres' spread in
# x and y is this close to degenerate (relative determinant).
_PLANE_CONDITION = 1e-9


@dataclass(frozen=True)
class LegState:
    """One leg's measured joint angles and rates (hip encoder, knee potentiometer)."""

    alpha_rad: float
    beta_rad: float
    alpha_rate_radps: float = 0.0
    beta_rate_radps: float = 0.0


def _rot_y_jacobian(sign: float, point: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    # u × r for u = sign·ŷ, r = point − pivot: sign·(r_z, 0, −r_x).
    return np.array([sign * (point[2] - pivot[2]), 0.0, -sign * (point[0] - pivot[0])])


def hip_point_frd_m(vehicle: VehicleParams, wheel: Wheel) -> np.ndarray:
    leg = vehicle.leg
    return np.array([_X_SIGN[wheel] * leg.hip_x_m, wheel.y_sign * leg.hip_y_m, 0.0])


@dataclass(frozen=True)
class LegJacobians:
    """Where one leg's parts are, and how a point carried by the lower link moves with α, β."""

    hip_m: np.ndarray
    knee_m: np.ndarray
    centre_m: np.ndarray
    x_sign: float

    def d_dalpha(self, point: np.ndarray) -> np.ndarray:
        """∂p/∂α for a point fixed to the leg (either link)."""
        return _rot_y_jacobian(self.x_sign, point, self.hip_m)

    def d_dbeta(self, point: np.ndarray) -> np.ndarray:
        """∂p/∂β for a point fixed to the lower link or the wheel."""
        return _rot_y_jacobian(-self.x_sign, point, self.knee_m)


def leg_jacobians(vehicle: VehicleParams, wheel: Wheel, leg: LegState) -> LegJacobians:
    knee = knee_frd_m(vehicle, wheel, leg.alpha_rad)
    # From the knee already at hand (`wheel_centre_frd_m` would place it again).
    centre = wheel_centre_from_knee_frd_m(vehicle, wheel, knee, leg.alpha_rad, leg.beta_rad)
    return LegJacobians(
        hip_m=hip_point_frd_m(vehicle, wheel),
        knee_m=np.array(knee),
        centre_m=np.array(centre),
        x_sign=_X_SIGN[wheel],
    )


@dataclass(frozen=True)
class GroundPlane:
    """The plane the wheels stand on, seen from the body: fitted through the wheel centres.

    `normal_frd` is the unit normal pointing out of the ground (≈ (0, 0, −1) on level ground
    with a level chassis). `ride_height_m` is the chassis reference point's distance from the
    ground along that normal. On flat ground this separates a tilted chassis (the legs differ)
    from a slope (the legs agree, gravity does not).
    """

    normal_frd: np.ndarray
    ride_height_m: float
    centroid_frd_m: np.ndarray


def ground_plane(vehicle: VehicleParams, jacobians: Mapping[Wheel, LegJacobians]) -> GroundPlane:
    # Least-squares plane z = a0 + a1 x + a2 y through the four centres; with three unknowns
    # and four points it also averages out a single wheel on a stone. The fit passes through
    # the centroid, so (a1, a2) solve the 2×2 normal equations of the centred points. Python
    # floats: four points, where numpy's per-call cost would dwarf the arithmetic.
    centres = [jacobians[w].centre_m.tolist() for w in _WHEELS]
    cx = sum(c[0] for c in centres) / 4.0
    cy = sum(c[1] for c in centres) / 4.0
    cz = sum(c[2] for c in centres) / 4.0
    dx = [c[0] - cx for c in centres]
    dy = [c[1] - cy for c in centres]
    dz = [c[2] - cz for c in centres]
    sxx, sxy, syy = _dot4(dx, dx), _dot4(dx, dy), _dot4(dy, dy)
    sxz, syz = _dot4(dx, dz), _dot4(dy, dz)
    det = sxx * syy - sxy * sxy
    if det > _PLANE_CONDITION * sxx * syy:
        a1 = (sxz * syy - syz * sxy) / det
        a2 = (syz * sxx - sxz * sxy) / det
    else:  # centres (nearly) on one line: no leg pose gives it, the minimum-norm fit does
        points = np.array(centres)
        design = np.column_stack([np.ones(4), points[:, 0], points[:, 1]])
        _, a1, a2 = np.linalg.lstsq(design, points[:, 2], rcond=None)[0].tolist()
    norm = math.sqrt(a1 * a1 + a2 * a2 + 1.0)
    n0, n1, n2 = a1 / norm, a2 / norm, -1.0 / norm
    # The fit passes through the centroid: the origin sits −n·c̄ above the centres' plane.
    height = -(n0 * cx + n1 * cy + n2 * cz) + vehicle.wheel.radius_m
    return GroundPlane(
        normal_frd=np.array([n0, n1, n2]),
        ride_height_m=height,
        centroid_frd_m=np.array([cx, cy, cz]),
    )


def _dot4(a: list[float], b: list[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def ground_tangent_frd(normal_frd: np.ndarray) -> np.ndarray:
    """Forward direction along the ground in a wheel's plane: t = n × ŷ, normalised.

    Written out, n × (0, 1, 0) = (−n_z, 0, n_x): the same products numpy's cross forms, with
    its exact multiplications by 0 and 1 left out."""
    n_x, n_z = float(normal_frd[0]), float(normal_frd[2])
    length = math.sqrt(n_z * n_z + n_x * n_x)
    return np.array([-n_z / length, 0.0, n_x / length])


def contact_point_frd_m(
    vehicle: VehicleParams, jac: LegJacobians, normal_frd: np.ndarray
) -> np.ndarray:
    """The rim point facing the ground: the wheel is a disc in the body x-z plane."""
    n_x, n_z = float(normal_frd[0]), float(normal_frd[2])
    length = math.sqrt(n_x * n_x + n_z * n_z)
    r = vehicle.wheel.radius_m
    c_x, c_y, c_z = jac.centre_m.tolist()
    return np.array([c_x - r * (n_x / length), c_y, c_z - r * (n_z / length)])


def total_com_frd_m(vehicle: VehicleParams, jacobians: Mapping[Wheel, LegJacobians]) -> np.ndarray:
    """Centre of mass of chassis, links and wheels (links as uniform rods)."""
    ch = vehicle.chassis
    leg = vehicle.leg
    half_upper, half_lower = leg.upper_mass_kg * 0.5, leg.lower_mass_kg * 0.5
    m_w = vehicle.wheel.mass_kg
    moment = [ch.mass_kg * ch.com_x_m, 0.0, ch.mass_kg * ch.com_z_m]
    for w in _WHEELS:
        j = jacobians[w]
        hip, knee, centre = j.hip_m.tolist(), j.knee_m.tolist(), j.centre_m.tolist()
        for a in range(3):
            moment[a] += half_upper * (hip[a] + knee[a])
            moment[a] += half_lower * (knee[a] + centre[a])
            moment[a] += m_w * centre[a]
    total = vehicle.total_mass_kg
    return np.array([moment[0] / total, moment[1] / total, moment[2] / total])


def gravity_torques_nm(
    vehicle: VehicleParams, jac: LegJacobians, gravity_frd_mps2: np.ndarray
) -> tuple[float, float]:
    """Generalised forces (hip, knee) of the leg's own weight: the w_s of SPEC §5.

    Each body's weight m·g on the Jacobian row of its centre, g·(u × (p − pivot)) with
    u = ±ŷ: only the x and z components enter (the leg lies in a body x-z plane)."""
    leg = vehicle.leg
    gx, gz = float(gravity_frd_mps2[0]), float(gravity_frd_mps2[2])
    hx, hz = float(jac.hip_m[0]), float(jac.hip_m[2])
    kx, kz = float(jac.knee_m[0]), float(jac.knee_m[2])
    cx, cz = float(jac.centre_m[0]), float(jac.centre_m[2])
    ux, uz = 0.5 * (hx + kx), 0.5 * (hz + kz)  # upper link's centre
    lx, lz = 0.5 * (kx + cx), 0.5 * (kz + cz)  # lower link's centre
    m_u, m_l, m_w = leg.upper_mass_kg, leg.lower_mass_kg, vehicle.wheel.mass_kg
    s = jac.x_sign
    hip = s * (
        m_u * (gx * (uz - hz) - gz * (ux - hx))
        + m_l * (gx * (lz - hz) - gz * (lx - hx))
        + m_w * (gx * (cz - hz) - gz * (cx - hx))
    )
    knee = -s * (m_l * (gx * (lz - kz) - gz * (lx - kx)) + m_w * (gx * (cz - kz) - gz * (cx - kx)))
    return hip, knee


def knee_spring_torque_nm(vehicle: VehicleParams, leg: LegState) -> float:
    """Torque of the knee spring and damper on β (end stops excluded)."""
    spring = vehicle.spring
    return (
        -spring.stiffness_nm_per_rad * (leg.beta_rad - spring.rest_angle_rad)
        - spring.damping_nms_per_rad * leg.beta_rate_radps
    )


def specific_force_at_rest_frd_mps2(attitude: Euler) -> Vec3:
    """What an ideal accelerometer reads at rest: the support force per kg, in body FRD.

    Rᵀ·(0, 0, −g) with R = r_ned_frd (`companion.frames.rotation_from_euler`): −g times R's
    bottom row (−sin θ, cos θ sin φ, cos θ cos φ), the products that matrix product forms
    (its other terms are exact zeros)."""
    cr, sr = math.cos(attitude.roll_rad), math.sin(attitude.roll_rad)
    cp, sp = math.cos(attitude.pitch_rad), math.sin(attitude.pitch_rad)
    g = -G_MPS2
    return (-sp * g, cp * sr * g, cp * cr * g)


@dataclass(frozen=True)
class PoseGeometry:
    """What the suspension core and the load estimate both need from one tick's leg angles,
    computed once per tick: the legs' Jacobians, the ground plane through the wheel centres,
    its forward tangent, the contact points and the rover's centre of mass (body FRD)."""

    jacobians: dict[Wheel, LegJacobians]
    plane: GroundPlane
    tangent_frd: np.ndarray
    contacts_frd_m: dict[Wheel, np.ndarray]
    com_frd_m: np.ndarray


def pose_geometry(vehicle: VehicleParams, legs: Mapping[Wheel, LegState]) -> PoseGeometry:
    jacs = {w: leg_jacobians(vehicle, w, legs[w]) for w in _WHEELS}
    plane = ground_plane(vehicle, jacs)
    n = plane.normal_frd
    return PoseGeometry(
        jacobians=jacs,
        plane=plane,
        tangent_frd=ground_tangent_frd(n),
        contacts_frd_m={w: contact_point_frd_m(vehicle, jacs[w], n) for w in _WHEELS},
        com_frd_m=total_com_frd_m(vehicle, jacs),
    )
