"""The estimator's output record: state, covariance, innovations, health, and its log names."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

__all__ = ["EstimatorStatus", "GpsState", "Innovation"]


class GpsState(Enum):
    WAITING = "waiting"  # no usable fix yet: not aligned
    OK = "ok"  # fixes pass the gate
    REJECTING = "rejecting"  # fixes fail the gate (a glitch), dead reckoning meanwhile
    LOST = "lost"  # no usable fix for gps.lost_timeout_s: dead reckoning


@dataclass(frozen=True)
class Innovation:
    """One measurement's innovation and its gate test (ratio < 1 passes, as EKF3's)."""

    source: str  # "gps_pos", "gps_vel", "odometry", "stationary", "heading"
    t_s: float
    innovation: tuple[float, ...]
    test_ratio: float  # Mahalanobis distance² / gate²
    accepted: bool


@dataclass(frozen=True)
class EstimatorStatus:
    t_s: float
    aligned: bool
    north_m: float
    east_m: float
    yaw_rad: float
    speed_mps: float  # along the body x axis, over the ground
    yaw_rate_radps: float  # bias-corrected, clockwise-positive (FRD z)
    gyro_bias_radps: float
    accel_bias_mps2: float
    gps_bias_north_m: float
    gps_bias_east_m: float
    odometry_scale_error: float  # k: slip-corrected encoders read v·(1 + k)
    heading_bias_rad: float  # the autopilot's yaw minus the estimate's (its slow error)
    horizontal_sigma_m: float  # 1σ along the worst horizontal direction
    yaw_sigma_rad: float
    speed_sigma_mps: float
    covariance: tuple[tuple[float, ...], ...]  # full P, state order of `model.S`
    gps_state: GpsState
    gps_resets: int  # times a persistent GPS offset was accepted (glitch timeout/radius)
    innovations: tuple[Innovation, ...]  # the last of each source
    position_ok: bool  # navigation may use the position
    ready_to_start: bool  # position_ok and uncertainty below health.start_horizontal_sigma_m
    reason: str  # why not, for the operator; "" when ok
    # Running sum of what the measurement updates changed in (north, east, yaw) since
    # alignment, resets left out: what the output predictor (output.py) feeds in gradually.
    corrections: tuple[float, ...] = ()

    @property
    def vel_ne_mps(self) -> tuple[float, float]:
        """Ground velocity: the rover moves along its heading (model.py)."""
        return (
            self.speed_mps * math.cos(self.yaw_rad),
            self.speed_mps * math.sin(self.yaw_rad),
        )

    def log_fields(self) -> dict[str, float]:
        """Everything, flat, for the run log: state, covariance diagonal, innovations."""
        out = {
            "t_s": self.t_s,
            "aligned": float(self.aligned),
            "north_m": self.north_m,
            "east_m": self.east_m,
            "yaw_rad": self.yaw_rad,
            "speed_mps": self.speed_mps,
            "yaw_rate_radps": self.yaw_rate_radps,
            "gyro_bias_radps": self.gyro_bias_radps,
            "accel_bias_mps2": self.accel_bias_mps2,
            "gps_bias_north_m": self.gps_bias_north_m,
            "gps_bias_east_m": self.gps_bias_east_m,
            "odometry_scale_error": self.odometry_scale_error,
            "heading_bias_rad": self.heading_bias_rad,
            "horizontal_sigma_m": self.horizontal_sigma_m,
            "gps_resets": float(self.gps_resets),
            "position_ok": float(self.position_ok),
            "ready_to_start": float(self.ready_to_start),
        }
        for i, row in enumerate(self.covariance):
            out[f"p{i}{i}"] = row[i]
        for inn in self.innovations:
            for j, value in enumerate(inn.innovation):
                out[f"{inn.source}_innov{j}"] = value
            out[f"{inn.source}_test_ratio"] = inn.test_ratio
            out[f"{inn.source}_accepted"] = float(inn.accepted)
        return out

    def named_values(self) -> dict[str, float]:
        """NAMED_VALUE_FLOAT names (at most 10 characters) and values, SI."""
        out = {
            "EST_N": self.north_m,
            "EST_E": self.east_m,
            "EST_YAW": self.yaw_rad,
            "EST_SPD": self.speed_mps,
            "EST_HSIG": self.horizontal_sigma_m,
            "EST_YSIG": self.yaw_sigma_rad,
            "EST_GBIAS": self.gyro_bias_radps,
            "EST_OK": 1.0 if self.position_ok else 0.0,
            "EST_RDY": 1.0 if self.ready_to_start else 0.0,
            "EST_GRST": float(self.gps_resets),
        }
        short = {"gps_pos": "GPS", "gps_vel": "GPSV", "odometry": "ODO", "heading": "HDG"}
        for inn in self.innovations:
            name = short.get(inn.source)
            if name is None:
                continue
            out[f"{name}_TR"] = inn.test_ratio
            out[f"{name}_IN"] = math.hypot(*inn.innovation)
        return out
