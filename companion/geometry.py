"""Leg kinematics and wheel geometry of the rover, from the vehicle description.

Wheel numbering (thesis eq. 3.5-3.6): 1 rear-left, 2 front-left, 3 front-right, 4 rear-right.
Positions are in body FRD (x forward, y right, z down) about the chassis reference point
unless the name says `_com` (about the centre of mass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from companion.params.vehicle import VehicleParams

__all__ = [
    "Wheel",
    "WheelGeometry",
    "knee_frd_m",
    "nominal_geometry",
    "wheel_centre_frd_m",
    "wheel_centre_from_knee_frd_m",
    "wheel_geometry",
]


class Wheel(IntEnum):
    """Thesis numbering; the value is the wheel's number."""

    REAR_LEFT = 1
    FRONT_LEFT = 2
    FRONT_RIGHT = 3
    REAR_RIGHT = 4

    @property
    def is_front(self) -> bool:
        return _FRONT[self._value_]

    @property
    def is_left(self) -> bool:
        return _LEFT[self._value_]

    @property
    def x_sign(self) -> float:
        """+1 for front legs (they reach forward), -1 for rear legs (mirrored)."""
        return 1.0 if _FRONT[self._value_] else -1.0

    @property
    def y_sign(self) -> float:
        """-1 on the left (FRD y points right), +1 on the right."""
        return -1.0 if _LEFT[self._value_] else 1.0


# Indexed by the wheel's number (index 0 unused): the control loop asks these about 90 times a
# tick, and a table lookup is several times cheaper than building and searching a tuple.
_FRONT = (False, False, True, True, False)
_LEFT = (False, True, True, False, False)


def hip_frd_m(vehicle: VehicleParams, wheel: Wheel) -> tuple[float, float, float]:
    leg = vehicle.leg
    return (wheel.x_sign * leg.hip_x_m, wheel.y_sign * leg.hip_y_m, 0.0)


def knee_frd_m(
    vehicle: VehicleParams, wheel: Wheel, alpha_rad: float
) -> tuple[float, float, float]:
    hx, hy, hz = hip_frd_m(vehicle, wheel)
    la = vehicle.leg.upper_length_m
    return (hx + wheel.x_sign * la * math.sin(alpha_rad), hy, hz + la * math.cos(alpha_rad))


def wheel_centre_frd_m(
    vehicle: VehicleParams, wheel: Wheel, alpha_rad: float, beta_rad: float
) -> tuple[float, float, float]:
    """Wheel centre from the leg angles."""
    knee = knee_frd_m(vehicle, wheel, alpha_rad)
    return wheel_centre_from_knee_frd_m(vehicle, wheel, knee, alpha_rad, beta_rad)


def wheel_centre_from_knee_frd_m(
    vehicle: VehicleParams,
    wheel: Wheel,
    knee_m: tuple[float, float, float],
    alpha_rad: float,
    beta_rad: float,
) -> tuple[float, float, float]:
    """Wheel centre from the knee's place: the lower link points at α − β from the vertical."""
    kx, ky, kz = knee_m
    lb = vehicle.leg.lower_length_m
    phi = alpha_rad - beta_rad
    return (kx + wheel.x_sign * lb * math.sin(phi), ky, kz + lb * math.cos(phi))


@dataclass(frozen=True)
class WheelGeometry:
    """Where the wheels are relative to the centre of mass, at one leg pose.

    `semi_wheelbase_m[w]` is e_i of the thesis (§5): the longitudinal distance from the CoM to
    wheel w's contact, positive for front wheels; `rear_axle_m` and `front_axle_m` are the
    thesis' a and b (mean of each axle), `half_track_m` its c.
    """

    semi_wheelbase_m: dict[Wheel, float]
    half_track_m: float
    wheel_drop_m: dict[Wheel, float]  # wheel centre below the reference point

    @property
    def rear_axle_m(self) -> float:
        e = self.semi_wheelbase_m
        return -0.5 * (e[Wheel.REAR_LEFT] + e[Wheel.REAR_RIGHT])

    @property
    def front_axle_m(self) -> float:
        e = self.semi_wheelbase_m
        return 0.5 * (e[Wheel.FRONT_LEFT] + e[Wheel.FRONT_RIGHT])


def wheel_geometry(
    vehicle: VehicleParams, alpha_rad: dict[Wheel, float], beta_rad: dict[Wheel, float]
) -> WheelGeometry:
    com_x = vehicle.chassis.com_x_m
    e: dict[Wheel, float] = {}
    drop: dict[Wheel, float] = {}
    for w in Wheel:
        x, _, z = wheel_centre_frd_m(vehicle, w, alpha_rad[w], beta_rad[w])
        e[w] = x - com_x
        drop[w] = z
    return WheelGeometry(semi_wheelbase_m=e, half_track_m=vehicle.half_track_m, wheel_drop_m=drop)


def nominal_geometry(vehicle: VehicleParams) -> WheelGeometry:
    """The wheel geometry with every leg at its nominal angles."""
    alpha = {w: vehicle.leg.alpha_nominal_rad for w in Wheel}
    beta = {w: vehicle.leg.beta_nominal_rad for w in Wheel}
    return wheel_geometry(vehicle, alpha, beta)
