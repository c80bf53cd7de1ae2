"""The perfect dead-reckoning bound (sitl_bridge.sensors.bound), and the filter beside it.

The bound is what an estimator that knew the rover's motion exactly would leave at the goal
with this GPS. On the offline thesis scenario (30 seeded runs, the rover standing 5.7 s before
it sets off, as in SITL) the companion's filter, which has to learn its heading and odometry
scale from the same fixes, is 0.25 m RMS from the truth at the stop where the bound is 0.18 m;
its own σ there says as much (0.18 m on its worse axis), and 8 runs in 10 end within 0.30 m
(the bound: 9 in 10).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.estimation.params import EstimationParams
from companion.params import load_named
from sitl_bridge.sensors.bound import goal_errors, perfect_dead_reckoning

WHITE_M, BIAS_M, TAU_S = 1.5, 0.1, 120.0


def test_with_white_noise_alone_the_bound_is_the_mean_of_the_fixes() -> None:
    rng = np.random.default_rng(4)
    errors = rng.normal(0.0, WHITE_M, (200, 2))
    t = np.arange(200) * 0.2
    b = perfect_dead_reckoning(errors, t, WHITE_M, 0.0, TAU_S)
    assert b.error_ne_m == pytest.approx(tuple(errors.mean(axis=0)), abs=1e-6)
    assert b.sigma_ne_m == pytest.approx((WHITE_M / math.sqrt(200),) * 2, rel=1e-4)


def test_the_drift_is_not_averaged_out() -> None:
    # Monte Carlo: 45 s of 5 Hz fixes with the simulator's receiver; the bound's error has
    # the spread its σ claims, and that σ is the white part over N and most of the drift.
    rng = np.random.default_rng(8)
    n, dt = 225, 0.2
    phi = math.exp(-dt / TAU_S)
    errs, sigmas = [], []
    for _ in range(400):
        beta = rng.normal(0.0, BIAS_M, 2)
        fixes = []
        for _k in range(n):
            fixes.append(beta + rng.normal(0.0, WHITE_M, 2))
            beta = phi * beta + rng.normal(0.0, BIAS_M * math.sqrt(1 - phi * phi), 2)
        b = perfect_dead_reckoning(np.array(fixes), np.arange(n) * dt, WHITE_M, BIAS_M, TAU_S)
        errs.append(b.error_ne_m)
        sigmas.append(b.sigma_ne_m[0])
    e = np.array(errs)
    sigma = float(np.mean(sigmas))
    assert np.std(e) == pytest.approx(sigma, rel=0.1)
    assert (
        math.hypot(WHITE_M / math.sqrt(n), 0.8 * BIAS_M)
        < sigma
        < math.hypot(WHITE_M / math.sqrt(n), BIAS_M)
    )
    assert np.mean(np.hypot(e[:, 0], e[:, 1]) <= 0.30) == pytest.approx(0.91, abs=0.05)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match="3 fix errors for 2 times"):
        perfect_dead_reckoning(np.zeros((3, 2)), np.zeros(2), WHITE_M, BIAS_M, TAU_S)
    with pytest.raises(ValueError, match="backwards"):
        perfect_dead_reckoning(np.zeros((2, 2)), np.array([1.0, 0.5]), WHITE_M, BIAS_M, TAU_S)


def test_the_filter_at_the_goal_is_near_the_bound_and_says_so() -> None:
    g = goal_errors(
        range(30), estimation_params=load_named("tuning/estimation.yaml", EstimationParams)
    )
    filt, bound = g.rms(g.filter_m), g.rms(g.bound_m)
    # It cannot beat an estimator that knows its motion; it loses 40 % to it, not more.
    assert bound < filt < 1.6 * bound
    # Consistent at the goal: the error it has is the error its covariance claims (2 axes,
    # the largest σ taken for both: an upper bound of the claim), within the spread of 30 runs.
    claimed = math.sqrt(np.mean(2.0 * g.filter_sigma_m**2))
    assert 0.75 * claimed < filt < 1.1 * claimed
    assert np.mean(g.filter_m <= 0.30) >= 0.7
