"""Simulated autopilot sensors: IMU, GPS and heading models fed from the plant's truth
(contract 5).

The bridge samples them at the rates it chooses (the `rate_hz` settings are the suggested
ones) and puts the samples in RAW_IMU / HIGHRES_IMU and GPS_RAW_INT, the heading model's
yaw in ATTITUDE.
"""

from sitl_bridge.sensors.gps import FixType, GpsEvent, GpsModel, GpsSample, events_from_params
from sitl_bridge.sensors.heading import HeadingModel
from sitl_bridge.sensors.imu import ImuModel, ImuSample
from sitl_bridge.sensors.params import (
    GpsEventParams,
    GpsParams,
    HeadingParams,
    ImuParams,
    SensorParams,
)

__all__ = [
    "FixType",
    "GpsEvent",
    "GpsEventParams",
    "GpsModel",
    "GpsParams",
    "GpsSample",
    "HeadingModel",
    "HeadingParams",
    "ImuModel",
    "ImuParams",
    "ImuSample",
    "SensorParams",
    "events_from_params",
]
