"""Frame conversions: every round trip holds to 1e-9 (property tests)."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.frames import (
    Euler,
    GeoPoint,
    Quaternion,
    enu_to_ned,
    euler_from_quaternion,
    euler_from_rotation,
    geodetic_from_ned,
    ned_from_geodetic,
    ned_to_enu,
    quaternion_from_euler,
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
    wrap_pi,
)

angle = st.floats(-math.pi, math.pi, allow_nan=False)
# Away from gimbal lock, where Z-Y-X Euler angles are unique.
pitch = st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, allow_nan=False)
eulers = st.builds(Euler, angle, pitch, angle)
metres = st.floats(-5000.0, 5000.0, allow_nan=False)
homes = st.builds(
    GeoPoint,
    st.floats(-80.0, 80.0),
    st.floats(-179.0, 179.0),
    st.floats(-100.0, 3000.0),
)


def angle_close(a: float, b: float, tol: float = 1e-9) -> bool:
    return abs(wrap_pi(a - b)) < tol


@given(eulers)
def test_euler_rotation_round_trip(e: Euler) -> None:
    back = euler_from_rotation(rotation_from_euler(e))
    assert angle_close(back.roll_rad, e.roll_rad)
    assert angle_close(back.pitch_rad, e.pitch_rad)
    assert angle_close(back.yaw_rad, e.yaw_rad)


@given(eulers)
def test_euler_quaternion_round_trip(e: Euler) -> None:
    back = euler_from_quaternion(quaternion_from_euler(e))
    assert angle_close(back.roll_rad, e.roll_rad)
    assert angle_close(back.pitch_rad, e.pitch_rad)
    assert angle_close(back.yaw_rad, e.yaw_rad)


@given(eulers)
def test_quaternion_rotation_agree(e: Euler) -> None:
    q = quaternion_from_euler(e)
    r = rotation_from_euler(e)
    assert np.allclose(rotation_from_quaternion(q), r, atol=1e-12)
    q2 = quaternion_from_rotation(r)
    # q and -q are the same rotation.
    assert (
        min(np.abs(q.as_array() - q2.as_array()).max(), np.abs(q.as_array() + q2.as_array()).max())
        < 1e-9
    )
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_rotation_convention_yaw_is_clockwise_from_north() -> None:
    # Yaw 90 deg: the body's forward axis points east.
    r = rotation_from_euler(Euler(0.0, 0.0, math.pi / 2))
    assert np.allclose(r @ np.array([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)
    # Positive pitch raises the nose: forward has a negative down component.
    r = rotation_from_euler(Euler(0.0, 0.1, 0.0))
    assert (r @ np.array([1.0, 0.0, 0.0]))[2] < 0.0
    # Positive roll lowers the right side: body y has a positive down component.
    r = rotation_from_euler(Euler(0.1, 0.0, 0.0))
    assert (r @ np.array([0.0, 1.0, 0.0]))[2] > 0.0


# Geodetic conversions pass through ECEF, whose coordinates (~6.4e6 m) are spaced 9.3e-10 m
# apart in float64: a metre-valued round trip is good to a few of those spacings, so it is held
# to 1e-8 m; angles round-trip to 1e-9 degrees (in fact about 1e-14).
ECEF_QUANTUM_TOL_M = 1e-8


@settings(max_examples=300)
@given(metres, metres, st.floats(-100.0, 100.0), homes)
def test_ned_geodetic_ned_round_trip(n: float, e: float, d: float, home: GeoPoint) -> None:
    point = geodetic_from_ned(n, e, d, home)
    n2, e2, d2 = ned_from_geodetic(point, home)
    assert max(abs(n2 - n), abs(e2 - e), abs(d2 - d)) < ECEF_QUANTUM_TOL_M


@settings(max_examples=300)
@given(homes, st.floats(-0.04, 0.04), st.floats(-0.04, 0.04), st.floats(-100.0, 100.0))
def test_geodetic_ned_geodetic_round_trip(
    home: GeoPoint, dlat: float, dlon: float, dalt: float
) -> None:
    point = GeoPoint(home.lat_deg + dlat, home.lon_deg + dlon, home.alt_m + dalt)
    back = geodetic_from_ned(*ned_from_geodetic(point, home), home)
    assert abs(back.lat_deg - point.lat_deg) < 1e-9
    assert abs(back.lon_deg - point.lon_deg) < 1e-9
    assert abs(back.alt_m - point.alt_m) < ECEF_QUANTUM_TOL_M


def test_geodetic_ned_directions() -> None:
    home = GeoPoint(45.0, 9.0, 100.0)
    n, e, d = ned_from_geodetic(GeoPoint(45.001, 9.0, 100.0), home)
    assert 110.0 < n < 112.0 and abs(e) < 1e-6
    n, e, d = ned_from_geodetic(GeoPoint(45.0, 9.001, 90.0), home)
    assert 78.0 < e < 80.0 and abs(d - 10.0) < 1e-3


# pymap3d is the reference for the closed-form ECEF path: agreement to 1e-6 m over +-5 km and
# altitudes -500 to +5000 m, at every latitude short of the poles (handled apart below).
reference_homes = st.builds(
    GeoPoint,
    st.floats(-89.9, 89.9),
    st.floats(-180.0, 180.0),
    st.floats(-500.0, 5000.0),
)
REFERENCE_TOL_M = 1e-6


@settings(max_examples=300)
@given(metres, metres, st.floats(-500.0, 500.0), reference_homes)
def test_geodetic_agrees_with_pymap3d(n: float, e: float, d: float, home: GeoPoint) -> None:
    point = geodetic_from_ned(n, e, d, home)
    ref = pymap3d.geodetic2ned(
        point.lat_deg, point.lon_deg, point.alt_m, home.lat_deg, home.lon_deg, home.alt_m
    )
    assert max(abs(float(ref[0]) - n), abs(float(ref[1]) - e), abs(float(ref[2]) - d)) < (
        REFERENCE_TOL_M
    )
    lat, lon, alt = pymap3d.ned2geodetic(n, e, d, home.lat_deg, home.lon_deg, home.alt_m)
    ours = ned_from_geodetic(GeoPoint(float(lat), float(lon), float(alt)), home)
    assert max(abs(ours[0] - n), abs(ours[1] - e), abs(ours[2] - d)) < REFERENCE_TOL_M


@pytest.mark.parametrize("pole_lat_deg", [90.0, -90.0])
def test_geodetic_at_the_poles(pole_lat_deg: float) -> None:
    home = GeoPoint(pole_lat_deg, 30.0, 200.0)
    # The pole itself: any longitude is the same point, the offset is zero.
    n, e, d = ned_from_geodetic(GeoPoint(pole_lat_deg, -120.0, 200.0), home)
    assert max(abs(n), abs(e), abs(d)) < ECEF_QUANTUM_TOL_M
    # Straight above the pole: the pole's latitude and the exact altitude (any longitude).
    above = geodetic_from_ned(0.0, 0.0, -50.0, home)
    assert above.lat_deg == pole_lat_deg and -180.0 < above.lon_deg <= 180.0
    assert abs(above.alt_m - 250.0) < ECEF_QUANTUM_TOL_M
    # Away from the axis the round trip holds and agrees with pymap3d.
    point = geodetic_from_ned(1200.0, -800.0, 3.0, home)
    back = ned_from_geodetic(point, home)
    assert max(abs(back[0] - 1200.0), abs(back[1] + 800.0), abs(back[2] - 3.0)) < 1e-8
    ref = pymap3d.geodetic2ned(point.lat_deg, point.lon_deg, point.alt_m, *home.__dict__.values())
    assert max(abs(float(r) - b) for r, b in zip(ref, back, strict=True)) < REFERENCE_TOL_M


def test_geodetic_across_the_antimeridian() -> None:
    home = GeoPoint(-16.5, 179.995, 10.0)  # Fiji
    east = geodetic_from_ned(0.0, 1000.0, 0.0, home)
    assert -180.0 < east.lon_deg < -179.98  # wrapped into (-180, 180]
    n, e, d = ned_from_geodetic(east, home)
    assert abs(n) < 1e-8 and abs(e - 1000.0) < 1e-8 and abs(d) < 1e-8
    # A longitude written as 180 + x or -180 + x is the same place.
    a = ned_from_geodetic(GeoPoint(-16.5, 180.004, 10.0), home)
    b = ned_from_geodetic(GeoPoint(-16.5, -179.996, 10.0), home)
    assert max(abs(x - y) for x, y in zip(a, b, strict=True)) < 1e-8


@pytest.mark.parametrize(
    ("point", "home", "word"),
    [
        (GeoPoint(45.0, 9.0), GeoPoint(90.5, 0.0), "home latitude 90.5"),
        (GeoPoint(-91.0, 9.0), GeoPoint(45.0, 9.0), "point latitude -91.0"),
        (GeoPoint(math.nan, 9.0), GeoPoint(45.0, 9.0), "not finite"),
        (GeoPoint(45.0, 9.0), GeoPoint(45.0, math.inf), "not finite"),
    ],
)
def test_geodetic_refuses_impossible_points(point: GeoPoint, home: GeoPoint, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        ned_from_geodetic(point, home)


def test_geodetic_from_ned_refuses_non_finite_offsets() -> None:
    with pytest.raises(ValueError, match="not finite"):
        geodetic_from_ned(math.nan, 0.0, 0.0, GeoPoint(45.0, 9.0))


@given(metres, metres, metres)
def test_ned_enu_round_trip(n: float, e: float, d: float) -> None:
    assert enu_to_ned(ned_to_enu((n, e, d))) == (n, e, d)
    assert ned_to_enu((n, e, d)) == (e, n, -d)


@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_pi_range(a: float) -> None:
    w = wrap_pi(a)
    assert -math.pi < w <= math.pi
    assert abs(math.sin(w) - math.sin(a)) < 1e-9 and abs(math.cos(w) - math.cos(a)) < 1e-9


def test_zero_quaternion_is_refused() -> None:
    import pytest

    with pytest.raises(ValueError):
        rotation_from_quaternion(Quaternion(0.0, 0.0, 0.0, 0.0))
