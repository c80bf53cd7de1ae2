"""Helpers of the navigation EKF tests: parameters, GPS fixes, a scripted rover."""

from __future__ import annotations

import dataclasses
import math

from companion.estimation import (
    AttitudeInput,
    EstimationParams,
    Estimator,
    GpsInput,
    ImuInput,
    OdometryInput,
)
from companion.frames import GeoPoint, geodetic_from_ned
from companion.params import defaults
from companion.wire_units import G_MPS2

HOME = GeoPoint(44.4949, 11.3426, 54.0)
RATE_HZ = 50.0
GPS_EVERY = 10  # 5 Hz
ACCEL_MPS2 = 0.5


def params(**sections: dict[str, object]) -> EstimationParams:
    """The defaults with `sections` changed, and the odometry calibrated for the scripted
    `Rover`, whose wheels read true (k = 0, where the defaults hold the PyBullet sand's)."""
    base = defaults(EstimationParams)
    base = dataclasses.replace(
        base, health=dataclasses.replace(base.health, init_odometry_scale_error=0.0)
    )
    changes = {
        name: dataclasses.replace(getattr(base, name), **values)
        for name, values in sections.items()
    }
    return dataclasses.replace(base, **changes)


def fix(t_s: float, north_m: float, east_m: float, **kw: object) -> GpsInput:
    p = geodetic_from_ned(north_m, east_m, 0.0, HOME)
    fields: dict[str, object] = {
        "fix_type": 3,
        "satellites": 12,
        "hdop": 0.9,
        "vel_ned_mps": (0.0, 0.0, 0.0),
        "h_acc_m": 1.0,
        "vel_acc_mps": 0.1,
    }
    fields.update(kw)
    return GpsInput(t_s, p.lat_deg, p.lon_deg, p.alt_m, **fields)  # type: ignore[arg-type]


class Rover:
    """Drives an estimator with ideal inputs of a rover going straight, speeding up from rest
    to `speed_mps` at `ACCEL_MPS2` (the IMU feels it)."""

    def __init__(
        self,
        est: Estimator,
        yaw_rad: float = 0.0,
        speed_mps: float = 0.0,
        gyro_bias_radps: float = 0.0,
    ) -> None:
        self.est, self.yaw, self.bias = est, yaw_rad, gyro_bias_radps
        self.target_speed, self.speed = speed_mps, 0.0
        self.north = self.east = 0.0
        self.k = 0
        self.gps_offset = (0.0, 0.0)
        self.gps_on = True
        self.gps_delay_s = 0.0
        self.slip = 0.0
        self.past: list[tuple[float, float, float]] = []

    def tick(self) -> None:
        t = self.k / RATE_HZ
        dt = 1.0 / RATE_HZ
        accel = 0.0
        if self.k:
            accel = min(ACCEL_MPS2, (self.target_speed - self.speed) / dt)
            mean_speed = self.speed + 0.5 * accel * dt
            self.speed += accel * dt
            self.north += mean_speed * math.cos(self.yaw) * dt
            self.east += mean_speed * math.sin(self.yaw) * dt
        self.past.append((t, self.north, self.east))
        self.est.fuse_attitude(AttitudeInput(t, 0.0, 0.0, self.yaw))
        self.est.predict(ImuInput(t, (accel, 0.0, -G_MPS2), (0.0, 0.0, self.bias)))
        wheel = self.speed / (1.0 - self.slip) if self.speed else 0.0
        self.est.fuse_odometry(OdometryInput(t, wheel, wheel, self.slip if self.speed else 0.0))
        if self.k % GPS_EVERY == 0 and self.gps_on:
            # The fix describes where the rover was gps_delay_s ago.
            t_then = t - self.gps_delay_s
            _, n, e = min(self.past, key=lambda p: abs(p[0] - t_then))
            vel = (self.speed * math.cos(self.yaw), self.speed * math.sin(self.yaw), 0.0)
            self.est.fuse_gps(
                fix(t, n + self.gps_offset[0], e + self.gps_offset[1], vel_ned_mps=vel)
            )
        self.k += 1

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds * RATE_HZ)):
            self.tick()

    def error_m(self) -> float:
        s = self.est.status()
        return math.hypot(s.north_m - self.north, s.east_m - self.east)
