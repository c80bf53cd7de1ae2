"""What no estimator with this GPS beats at the goal: the perfect dead-reckoning bound.

An estimator that knew the rover's motion exactly (heading, odometry scale and slip all
perfect) still takes its absolute position from the fixes alone. With the truth's
displacement d_k known, each fix z_k = p_0 + d_k + β_k + w_k is a measurement of the start
p_0 with the receiver's errors: y_k = z_k - d_k = p_0 + β_k + w_k, β first-order Gauss-Markov
(σ_β, τ: the drift), w white (σ_w). The best linear estimate of p_0 from a flat prior is a
Kalman filter on [p_0, β] run over the y_k, one per axis; its error p̂_0 - p_0 is the error it
leaves at every point of the run, the goal included, and sqrt(P_00) its 1σ. Offline the
truth is known, so y_k - p_0 is the fix error against the truth at the fix's own time.

No causal or smoothing estimator does better on average: at the last fix, a smoother's
estimate is the filter's, and this filter's model holds exactly. With white noise alone the
bound is σ_w / sqrt(N) per axis; the drift does not average out, so a long run is left with
about σ_β per axis (a perfect dead-reckoner on the 5 Hz, 1.5 m receiver over a 45 s run:
0.10 m of white noise and about 0.1 m of drift per axis, ~0.19 m horizontal RMS; 9 runs in 10
within 0.30 m).

`goal_errors` puts the companion's filter beside the bound on the offline thesis scenario
(`replay`), at the instant the rover stops on the goal (not after it has stood there).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion.estimation.params import EstimationParams
from companion.params import defaults
from sitl_bridge.sensors.params import SensorParams
from sitl_bridge.sensors.replay import replay
from sitl_bridge.sensors.scenarios import thesis_route

__all__ = ["DeadReckoningBound", "GoalErrors", "goal_errors", "perfect_dead_reckoning"]


@dataclass(frozen=True)
class DeadReckoningBound:
    error_ne_m: tuple[float, float]  # the position error it leaves (estimate minus truth)
    sigma_ne_m: tuple[float, float]  # its 1σ per axis

    @property
    def error_m(self) -> float:
        return math.hypot(*self.error_ne_m)


def perfect_dead_reckoning(
    fix_error_ne_m: np.ndarray,
    t_s: np.ndarray,
    white_m: float,
    bias_sigma_m: float,
    bias_time_constant_s: float,
) -> DeadReckoningBound:
    """The bound from the fixes' errors (fix minus truth at the fix's time, (n, 2)) at `t_s`."""
    errors = np.asarray(fix_error_ne_m, float).reshape(-1, 2)
    times = np.asarray(t_s, float).reshape(-1)
    if len(errors) == 0 or len(errors) != len(times):
        raise ValueError(f"{len(errors)} fix errors for {len(times)} times: need one per fix")
    if np.any(np.diff(times) < 0.0):
        raise ValueError("fix times must not go backwards")
    # One filter for both axes: the covariance and the gain do not depend on the fixes, so
    # the state [p_0, β] has a column per axis (north, east) and P is shared.
    x = np.zeros((2, 2))
    # Flat prior on p_0 (a large variance), the drift at its stationary variance.
    P = np.diag([1e8, bias_sigma_m**2])
    H = np.array([1.0, 1.0])
    last_t = times[0]
    for t, y in zip(times, errors, strict=True):
        phi = math.exp(-(t - last_t) / bias_time_constant_s)
        last_t = t
        F = np.diag([1.0, phi])
        Q = np.diag([0.0, bias_sigma_m**2 * (1.0 - phi * phi)])
        x = F @ x
        P = F @ P @ F.T + Q
        s = float(H @ P @ H) + white_m**2
        K = P @ H / s
        x = x + np.outer(K, y - H @ x)
        P = P - np.outer(K, H @ P)
    sigma_m = math.sqrt(P[0, 0])
    return DeadReckoningBound((float(x[0, 0]), float(x[0, 1])), (sigma_m, sigma_m))


@dataclass(frozen=True)
class GoalErrors:
    filter_m: np.ndarray  # (runs,) horizontal error of the filter's position at the stop
    filter_sigma_m: np.ndarray  # (runs,) its reported largest 1σ there
    bound_m: np.ndarray  # (runs,) the perfect dead-reckoner's error on the same fixes

    @staticmethod
    def rms(values: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(values))))


def goal_errors(
    seeds: Sequence[int],
    settle_s: float = 5.7,
    estimation_params: EstimationParams | None = None,
    sensor_params: SensorParams | None = None,
) -> GoalErrors:
    """The filter and the bound at the goal of the offline thesis scenario, one run a seed;
    `settle_s` at rest before the start (the SITL rover waits ~5.7 s for the start gate)."""
    sensors = sensor_params or defaults(SensorParams)
    gps = sensors.gps
    filt, sig, bound = [], [], []
    for seed in seeds:
        r = replay(
            thesis_route(),
            seed,
            sensor_params=sensors,
            estimation_params=estimation_params,
            settle_s=settle_s,
        )
        stop = int(np.searchsorted(r.t_s, r.t_s[-1] - settle_s))  # the route's end, not after
        filt.append(float(np.linalg.norm(r.estimate_ne_m[stop] - r.truth_ne_m[stop])))
        sig.append(float(r.horizontal_sigma_m[stop]))
        used = r.gps_t_s <= r.t_s[stop]
        fix_t = r.gps_t_s[used] - gps.latency_s  # the instant each fix describes
        truth = np.stack([np.interp(fix_t, r.t_s, r.truth_ne_m[:, k]) for k in range(2)], axis=1)
        b = perfect_dead_reckoning(
            r.gps_ne_m[used] - truth,
            r.gps_t_s[used],
            gps.horizontal_noise_m,
            gps.bias_sigma_m,
            gps.bias_time_constant_s,
        )
        bound.append(b.error_m)
    return GoalErrors(np.array(filt), np.array(sig), np.array(bound))
