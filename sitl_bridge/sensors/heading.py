"""The autopilot's yaw as its EKF reports it on a rover with a compass: truth plus a compass error.

ArduPilot's SITL builds its magnetometer from the earth field (WMM tables) rotated into the
body, plus a ground-level anomaly (SIM_MAG_ALY, a fixed NED vector: full strength for a rover
on the ground), an offset and soft-iron matrix the calibration has to take out (SIM_MAG1_OFS,
_DIA, _ODI), motor interference proportional to the battery current (SIM_MAG_MOT) and noise
(SIM_MAG_RND). The bridge has no magnetometer message for the companion to fuse, only the
autopilot's yaw in ATTITUDE, so the model is of what those terms leave in that yaw after the
autopilot's calibration and EKF:

    ψ_reported = ψ + b + A sin(ψ + φ) + w

- b, slow (first-order Gauss-Markov, σ `bias_sigma`, `bias_time_constant_s`): what no
  calibration removes: the local anomaly of the ground, the declination table's error and the
  interference of the rover's own currents, changing as the rover moves on over metres.
- A sin(ψ + φ), the once-per-turn error: a residual hard-iron field δb left by the
  calibration adds to the earth's horizontal field B_h and turns the measured heading by about
  |δb| / B_h · sin(ψ + φ) (φ the residual's direction, drawn per run). ArduPilot accepts a
  calibration whose fit residual is below COMPASS_CAL_FIT (16 mG by default); at the ERC site
  (50.9° N: about 500 mG at 67° inclination, B_h ≈ 195 mG) that is up to 4.7° at the limit and
  about 2° for a good calibration (7-8 mG). It is what makes the error change when the rover
  pivots, which a constant offset would not.
- w, white: what the EKF lets through of the magnetometer's noise at the message rate.

`mode: perfect`: the truth, no error.
"""

from __future__ import annotations

import math

import numpy as np

from companion.frames import wrap_pi
from sitl_bridge.plant import PlantTruth
from sitl_bridge.sensors.params import SensorParams

__all__ = ["HeadingModel"]


class HeadingModel:
    """Samples the plant's yaw as the autopilot would report it."""

    def __init__(self, params: SensorParams, rng: np.random.Generator) -> None:
        self._p = params.heading
        self._perfect = params.mode == "perfect"
        self._rng = rng
        # Drawn in either mode (the same stream); `mode: perfect` never reads it.
        self._bias_rad = float(rng.normal(0.0, 1.0)) * self._p.bias_sigma_rad
        self._phase_rad = float(rng.uniform(-math.pi, math.pi))
        self._last_t_s: float | None = None
        self._error_rad = 0.0

    @property
    def error_rad(self) -> float:
        """The error of the last sample (for tests and logs)."""
        return self._error_rad

    def sample(self, truth: PlantTruth) -> float:
        """The reported yaw (-π, π] at `truth.t_s`; samples come in time order."""
        t_s = truth.t_s
        if self._last_t_s is not None and t_s < self._last_t_s:
            raise ValueError(f"heading sampled at {t_s} s after {self._last_t_s} s")
        yaw = truth.attitude.yaw_rad
        if self._perfect:
            self._last_t_s, self._error_rad = t_s, 0.0
            return wrap_pi(yaw)
        if self._last_t_s is not None:
            # Discrete first-order Gauss-Markov: its variance stays σ² whatever the step.
            phi = math.exp(-(t_s - self._last_t_s) / self._p.bias_time_constant_s)
            drive = self._p.bias_sigma_rad * math.sqrt(1.0 - phi * phi)
            self._bias_rad = phi * self._bias_rad + drive * float(self._rng.normal())
        self._last_t_s = t_s
        once_per_turn = self._p.hard_iron_rad * math.sin(yaw + self._phase_rad)
        white = self._p.noise_rad * float(self._rng.normal())
        self._error_rad = self._bias_rad + once_per_turn + white
        return wrap_pi(yaw + self._error_rad)
