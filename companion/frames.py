"""The frames of the project, stated once, and the conversions between them.

World frame: **NED**, local north-east-down about a home point (MAVLink's LOCAL_NED). Positions
`pos_ned_m`, velocities `vel_ned_mps`.

Body frame: **FRD**, x forward, y right, z down, origin at the chassis reference point (see
`companion.params.vehicle`). Angular rates `omega_frd_radps`.

Attitude: intrinsic Z-Y-X Euler angles (yaw ψ, pitch θ, roll φ) as MAVLink's ATTITUDE message
gives them; yaw is clockwise from north seen from above, in (-π, π]. Quaternions are
(w, x, y, z), the rotation of body FRD into NED, as in ATTITUDE_QUATERNION. A rotation matrix
`r_ned_frd` maps body vectors to NED: v_ned = r_ned_frd @ v_frd.

The thesis writes its planar equations in x-forward, y-left with ψ counter-clockwise. The same
equations hold unchanged in NED/FRD (both frames are right-handed about their own z axis) once
y and ψ change sign; the thesis scenario's goal (X, Y) = (10, 15) m is read as 10 m north and
15 m east, as the project's requirements state it.

Simulator world frame: **ENU** (x east, y north, z up), PyBullet's convention with gravity
along -z. Only the simulator speaks it, through the `ned_to_enu`/`enu_to_ned` pairs here.

Geodetic: WGS-84 latitude and longitude in degrees, altitude in metres; conversions to and from
local NED go through ECEF in closed form (pymap3d is the reference they are tested against).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "Euler",
    "GeoPoint",
    "Quaternion",
    "enu_to_ned",
    "euler_from_quaternion",
    "euler_from_rotation",
    "geodetic_from_ned",
    "ned_from_geodetic",
    "ned_to_enu",
    "quaternion_from_euler",
    "quaternion_from_rotation",
    "rotation_from_euler",
    "rotation_from_quaternion",
    "wrap_pi",
]


@dataclass(frozen=True)
class GeoPoint:
    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


@dataclass(frozen=True)
class Euler:
    """Z-Y-X Euler angles of body FRD relative to NED."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True)
class Quaternion:
    """Unit quaternion (w, x, y, z): rotation of body FRD into NED."""

    w: float
    x: float
    y: float
    z: float

    def as_array(self) -> np.ndarray:
        return np.array([self.w, self.x, self.y, self.z])


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped to (-π, π]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


# --- geodetic <-> local NED -------------------------------------------------------------------
#
# Closed form through Earth-centred Earth-fixed (ECEF) coordinates in plain `math`, the way
# ArduPilot's `Location` and PX4's `MapProjection` keep their hot paths free of library calls;
# pymap3d stays the reference the tests hold these functions to (1e-6 m over +-5 km, -500 to
# +5000 m; in fact ~1e-9 m, the spacing of float64 at ECEF magnitudes).

# WGS-84 defining constants (NIMA TR8350.2 table 3.1), as pymap3d's default ellipsoid has them.
_WGS84_A_M = 6378137.0
_WGS84_F = 1.0 / 298.257223563
_WGS84_E2 = _WGS84_F * (2.0 - _WGS84_F)
_WGS84_B_M = _WGS84_A_M * (1.0 - _WGS84_F)
_WGS84_EP2 = _WGS84_E2 / (1.0 - _WGS84_E2)  # second eccentricity squared

# Fixed-point steps after Bowring's start: each shrinks the latitude error by about e^2 (~1/150),
# and Bowring's start is already within ~1e-10 rad below 10 km altitude, so two reach float64.
_LATITUDE_STEPS = 2


@dataclass(frozen=True)
class _HomeFrame:
    """A home point's ECEF position and the trigonometry of its NED axes, computed once."""

    x_m: float
    y_m: float
    z_m: float
    sin_lat: float
    cos_lat: float
    sin_lon: float
    cos_lon: float


def _check_geodetic(point: GeoPoint, what: str) -> None:
    if not (
        math.isfinite(point.lat_deg) and math.isfinite(point.lon_deg) and math.isfinite(point.alt_m)
    ):
        raise ValueError(f"{what} {point} is not finite")
    if not -90.0 <= point.lat_deg <= 90.0:
        raise ValueError(f"{what} latitude {point.lat_deg} deg is outside [-90, 90]")


def _ecef_from_geodetic(lat_rad: float, lon_rad: float, alt_m: float) -> tuple[float, float, float]:
    sin_lat = math.sin(lat_rad)
    cos_lat = math.cos(lat_rad)
    normal_m = _WGS84_A_M / math.sqrt(1.0 - _WGS84_E2 * sin_lat * sin_lat)
    r_m = (normal_m + alt_m) * cos_lat
    return (
        r_m * math.cos(lon_rad),
        r_m * math.sin(lon_rad),
        (normal_m * (1.0 - _WGS84_E2) + alt_m) * sin_lat,
    )


@lru_cache(maxsize=16)
def _home_frame(lat_deg: float, lon_deg: float, alt_m: float) -> _HomeFrame:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    x, y, z = _ecef_from_geodetic(lat, lon, alt_m)
    return _HomeFrame(x, y, z, math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon))


def _frame_of(home: GeoPoint) -> _HomeFrame:
    _check_geodetic(home, "home")
    return _home_frame(home.lat_deg, home.lon_deg, home.alt_m)


def ned_from_geodetic(point: GeoPoint, home: GeoPoint) -> tuple[float, float, float]:
    """Local NED (m) of `point` about `home`, on the WGS-84 ellipsoid.

    The ECEF difference rotated into the home's NED axes. Defined everywhere, poles included
    (at a pole the home's longitude picks which meridian is "north"); a latitude outside
    [-90, 90] deg or a non-finite coordinate raises `ValueError`.
    """
    frame = _frame_of(home)
    _check_geodetic(point, "point")
    x, y, z = _ecef_from_geodetic(
        math.radians(point.lat_deg), math.radians(point.lon_deg), point.alt_m
    )
    dx, dy, dz = x - frame.x_m, y - frame.y_m, z - frame.z_m
    # ECEF -> ENU rotation about the home (east, north, up), then to NED.
    t = frame.cos_lon * dx + frame.sin_lon * dy
    east = -frame.sin_lon * dx + frame.cos_lon * dy
    north = -frame.sin_lat * t + frame.cos_lat * dz
    up = frame.cos_lat * t + frame.sin_lat * dz
    return north, east, -up


def geodetic_from_ned(north_m: float, east_m: float, down_m: float, home: GeoPoint) -> GeoPoint:
    """Inverse of `ned_from_geodetic`, to 1e-9 m.

    Latitude by Bowring's formula (1976) refined by fixed-point steps; altitude by the form
    that stays exact at the poles, h = p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2(lat)).
    Longitude is in (-180, 180] deg, wrapped across the antimeridian; on the polar axis itself
    it is 0. Non-finite input raises `ValueError`.
    """
    frame = _frame_of(home)
    if not (math.isfinite(north_m) and math.isfinite(east_m) and math.isfinite(down_m)):
        raise ValueError(f"NED offset ({north_m}, {east_m}, {down_m}) m is not finite")
    up_m = -down_m
    t = -frame.sin_lat * north_m + frame.cos_lat * up_m
    x = frame.x_m + frame.cos_lon * t - frame.sin_lon * east_m
    y = frame.y_m + frame.sin_lon * t + frame.cos_lon * east_m
    z = frame.z_m + frame.cos_lat * north_m + frame.sin_lat * up_m
    p = math.hypot(x, y)
    # Bowring's start: the parametric latitude, then the geodetic one from it.
    beta = math.atan2(z * _WGS84_A_M, p * _WGS84_B_M)
    sin_b, cos_b = math.sin(beta), math.cos(beta)
    lat = math.atan2(z + _WGS84_EP2 * _WGS84_B_M * sin_b**3, p - _WGS84_E2 * _WGS84_A_M * cos_b**3)
    for _ in range(_LATITUDE_STEPS):
        sin_lat = math.sin(lat)
        normal_m = _WGS84_A_M / math.sqrt(1.0 - _WGS84_E2 * sin_lat * sin_lat)
        lat = math.atan2(z + _WGS84_E2 * normal_m * sin_lat, p)
    sin_lat, cos_lat = math.sin(lat), math.cos(lat)
    alt = p * cos_lat + z * sin_lat - _WGS84_A_M * math.sqrt(1.0 - _WGS84_E2 * sin_lat * sin_lat)
    lon_deg = math.degrees(math.atan2(y, x)) if p > 0.0 else 0.0
    if lon_deg == -180.0:
        lon_deg = 180.0
    return GeoPoint(math.degrees(lat), lon_deg, alt)


# --- NED <-> simulator ENU --------------------------------------------------------------------


def ned_to_enu(vec_ned: tuple[float, float, float]) -> tuple[float, float, float]:
    n, e, d = vec_ned
    return (e, n, -d)


def enu_to_ned(vec_enu: tuple[float, float, float]) -> tuple[float, float, float]:
    e, n, u = vec_enu
    return (n, e, -u)


# --- attitude ---------------------------------------------------------------------------------


def rotation_from_euler(euler: Euler) -> np.ndarray:
    """r_ned_frd = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr = math.cos(euler.roll_rad), math.sin(euler.roll_rad)
    cp, sp = math.cos(euler.pitch_rad), math.sin(euler.pitch_rad)
    cy, sy = math.cos(euler.yaw_rad), math.sin(euler.yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_from_rotation(r_ned_frd: np.ndarray) -> Euler:
    """Inverse of `rotation_from_euler`; at gimbal lock (|pitch| = 90°) roll is set to 0."""
    sp = -float(np.clip(r_ned_frd[2, 0], -1.0, 1.0))
    pitch = math.asin(sp)
    if abs(sp) > 1.0 - 1e-12:
        roll = 0.0
        yaw = math.atan2(-r_ned_frd[0, 1], r_ned_frd[1, 1])
    else:
        roll = math.atan2(r_ned_frd[2, 1], r_ned_frd[2, 2])
        yaw = math.atan2(r_ned_frd[1, 0], r_ned_frd[0, 0])
    return Euler(roll, pitch, yaw)


def quaternion_from_euler(euler: Euler) -> Quaternion:
    cr, sr = math.cos(euler.roll_rad / 2), math.sin(euler.roll_rad / 2)
    cp, sp = math.cos(euler.pitch_rad / 2), math.sin(euler.pitch_rad / 2)
    cy, sy = math.cos(euler.yaw_rad / 2), math.sin(euler.yaw_rad / 2)
    return Quaternion(
        w=cr * cp * cy + sr * sp * sy,
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
    )


def euler_from_quaternion(q: Quaternion) -> Euler:
    return euler_from_rotation(rotation_from_quaternion(q))


def rotation_from_quaternion(q: Quaternion) -> np.ndarray:
    n = math.sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z)
    if n == 0.0:
        raise ValueError("zero quaternion has no rotation")
    w, x, y, z = q.w / n, q.x / n, q.y / n, q.z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rotation(r: np.ndarray) -> Quaternion:
    """Shepperd's method: numerically safe for every rotation; returns w >= 0."""
    tr = float(r[0, 0] + r[1, 1] + r[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x, y, z = (
            0.25 * s,
            (r[2, 1] - r[1, 2]) / s,
            (r[0, 2] - r[2, 0]) / s,
            (r[1, 0] - r[0, 1]) / s,
        )
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x, y, z = (
            (r[2, 1] - r[1, 2]) / s,
            0.25 * s,
            (r[0, 1] + r[1, 0]) / s,
            (r[0, 2] + r[2, 0]) / s,
        )
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x, y, z = (
            (r[0, 2] - r[2, 0]) / s,
            (r[0, 1] + r[1, 0]) / s,
            0.25 * s,
            (r[1, 2] + r[2, 1]) / s,
        )
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x, y, z = (
            (r[1, 0] - r[0, 1]) / s,
            (r[0, 2] + r[2, 0]) / s,
            (r[1, 2] + r[2, 1]) / s,
            0.25 * s,
        )
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return Quaternion(float(w), float(x), float(y), float(z))
