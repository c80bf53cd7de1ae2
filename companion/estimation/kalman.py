"""filterpy's EKF as the estimator uses it, and the horizontal uncertainty it reports."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

__all__ = ["ProcessEkf", "largest_sigma_m"]


def largest_sigma_m(p_ne: np.ndarray) -> float:
    """1σ along the worst direction: √ of the larger eigenvalue of a 2×2 covariance."""
    half_sum = 0.5 * (p_ne[0, 0] + p_ne[1, 1])
    half_diff = 0.5 * (p_ne[0, 0] - p_ne[1, 1])
    return math.sqrt(half_sum + math.hypot(half_diff, p_ne[0, 1]))


class ProcessEkf(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear state propagation supplied per step."""

    def __init__(self, dim_x: int) -> None:
        super().__init__(dim_x=dim_x, dim_z=2)
        self.x: np.ndarray = np.zeros(dim_x)  # 1-D: filterpy's update keeps the shape
        self.fx: Callable[[np.ndarray], np.ndarray] = lambda x: x

    def predict_x(self, u: object = 0) -> None:
        self.x = self.fx(self.x)
