"""What the emulated autopilot knows at one instant: the state its telemetry reports.

A `Snapshot` is built once per tick (and when a message must report the state at once); the
messages of `telemetry.py` are built from it. Quantities several messages share are computed
once per snapshot (the geodetic position is a few hundred microseconds of iteration).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol

from companion.frames import Euler, GeoPoint, geodetic_from_ned, wrap_pi
from sitl_bridge.plant import PlantTruth

__all__ = ["BatteryState", "GpsLike", "ImuLike", "Snapshot", "Status", "Vec3"]

Vec3 = tuple[float, float, float]


class ImuLike(Protocol):
    """What the bridge needs of an IMU sample (sitl_bridge.sensors.ImuSample fits)."""

    @property
    def t_s(self) -> float: ...
    @property
    def accel_frd_mps2(self) -> Vec3: ...
    @property
    def gyro_frd_radps(self) -> Vec3: ...


class GpsLike(Protocol):
    """What the bridge needs of a GPS fix (sitl_bridge.sensors.GpsSample fits)."""

    @property
    def t_s(self) -> float: ...
    @property
    def lat_deg(self) -> float: ...
    @property
    def lon_deg(self) -> float: ...
    @property
    def alt_m(self) -> float: ...
    @property
    def vel_ned_mps(self) -> Vec3: ...
    @property
    def fix_type(self) -> int: ...
    @property
    def satellites(self) -> int: ...
    @property
    def hdop(self) -> float: ...
    @property
    def h_acc_m(self) -> float: ...
    @property
    def vel_acc_mps(self) -> float: ...


@dataclass(frozen=True)
class BatteryState:
    voltage_v: float
    current_a: float
    consumed_ah: float
    remaining_frac: float  # 0..1


@dataclass(frozen=True)
class Status:
    """The autopilot's own state, as the heartbeat and status messages report it."""

    mav_autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    armed: bool
    mission_seq: int
    mission_total: int
    mission_running: bool
    mission_complete: bool
    servo_pwm_us: tuple[int, ...]  # 16 outputs
    guided_target: GeoPoint | None


@dataclass(frozen=True)
class Snapshot:
    t_s: float
    truth: PlantTruth
    imu: ImuLike
    gps: GpsLike
    battery: BatteryState
    home: GeoPoint
    unix_time_s: float
    status: Status
    origin: GeoPoint  # where the plant's NED frame is anchored (fixed for the whole run)
    ahrs_yaw_rad: float | None = None  # the autopilot's yaw (sensors.HeadingModel); None: truth

    @functools.cached_property
    def position(self) -> GeoPoint:
        """The plant's position, geodetic, about the fixed NED origin."""
        n, e, d = self.truth.pos_ned_m
        return geodetic_from_ned(n, e, d, self.origin)

    @functools.cached_property
    def euler(self) -> Euler:
        """The plant's attitude with yaw wrapped: a plant may integrate yaw past ±π."""
        a = self.truth.attitude
        return Euler(a.roll_rad, a.pitch_rad, wrap_pi(a.yaw_rad))

    @functools.cached_property
    def ahrs_euler(self) -> Euler:
        """The autopilot's attitude estimate: the plant's, with the heading model's yaw."""
        if self.ahrs_yaw_rad is None:
            return self.euler
        a = self.truth.attitude
        return Euler(a.roll_rad, a.pitch_rad, wrap_pi(self.ahrs_yaw_rad))
