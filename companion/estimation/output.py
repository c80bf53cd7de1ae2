"""The state the controllers steer by: the filter's, its corrections fed in over a time constant.

Why not hand the controllers the filter's own state: every 0.2 s a GPS fix (and the autopilot's
yaw) corrects the estimate by a step, centimetres of position and tenths of a degree of yaw
with the simulator's u-blox-class receiver (1.5 m white noise per axis). L1 turns a sideways
step of the position into a step of the demanded yaw rate (a 5 cm step on the 0.68 m L1
distance of the cruise is 4° of η, about 0.1 rad/s), and the rover answers each with a jerk of
its wheels that rocks the chassis on its springs. On the final approach, where L1 shrinks to
the distance left, a 1-2 cm step is as far as the rover moves between fixes: the goal jumps
beside or behind it and guidance pivots on the spot to face it again. PyBullet thesis run,
seeds 1-3, on the raw state: max roll 0.9-1.8° (0.36° on the truth state), a pivot on the
goal on two seeds, 41.4-44.8 s (40.6 s); on this output (3 s): 0.43-0.49°, 40.4-41.8 s.

ArduPilot's EKF3 does not hand its controllers the filter's state either: its output predictor
(`calcOutputStates`) propagates a copy of the state with the latest IMU data and pulls it
towards the filter's through a complementary filter of time constant `EK3_TAU_OUTPUT`, so a
correction reaches the controllers as a ramp, not a step. Our filter already runs at the
current time (a delayed fix is fused at its own time and the correction carried forward,
`history.py`), so only the second half is needed, and needs no second strapdown: the output is
the filter's state minus the part of its recent corrections not yet passed on,

    output = x - λ,   λ(k) = (λ(k-1) + Δc(k)) · exp(-Δt/τ)

where Δc(k) is what the measurement updates changed in north, east and yaw since the last tick.
The prediction (gyro, accelerometer: smooth) reaches the output at once, the corrections as a
first-order lag of time constant τ (`output.time_constant_s`): the complementary split of
EKF3, high frequencies from the inertial propagation, low ones from the measurements. The
filter's own state, covariance, gating and its NAMED_VALUE_FLOAT are untouched; only what the
controllers and the run log read is smoothed.

The speed is handed through as the filter has it. Its corrections are not 5 Hz steps but a
steady stream: the 50 Hz odometry takes out, tick after tick, what the accelerometer's
integration adds (its bias not yet learned, the pitch of the rocking chassis). A lag turns a
steady stream into a steady offset, λ = rate × τ: on the PyBullet thesis run a lagged speed
read 0.007-0.03 m/s above the filter's, and the rover, held at 0.5 m/s on it, drove 1.5-6 %
slow. EKF3 takes such offsets out with an integral term in its tracking loop; position and yaw
here have no steady stream once the filter has converged (seed 2, from 30 s on: the lag within
±6 cm and ±0.5°, zero on average), so the plain lag serves them. The price is paid while the
filter still converges, the first ten seconds after the start: there the output trails the
filter's corrections by up to 0.15 m, and over the whole run it is 0.35 m RMS from the truth
where the filter is 0.31 m (seed 2). At the goal the rover stops where the output says the
goal is, so what is still held back then stays in the final error: over seeds 1-10 the lag at
the stop was 2-10 cm, the output 0.27 m RMS from the truth there and the filter 0.24 m; had the
rover stopped on the filter's position it would have ended 0.25 m RMS from the goal instead of
0.28 m (the same 7 runs in 10 within 0.30 m). A shorter lag (1 s), one shortened at low speed,
or one kept only across the heading did not turn that into a smaller final error and rocked
the chassis more (params/tuning/estimation.yaml records the runs).

A position reset of the filter (a glitch accepted, `Estimator._reset_position`) is not a
correction to smooth: as EKF3 moves its output states by a reset's delta at once, it reaches
the output in the same tick (the estimator leaves resets out of `EstimatorStatus.corrections`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.estimation.params import OutputParams
from companion.estimation.status import EstimatorStatus
from companion.frames import wrap_pi

__all__ = ["OutputEstimate", "OutputState", "output_start", "output_step"]

Triple = tuple[float, float, float]  # north_m, east_m, yaw_rad
_ZERO: Triple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OutputState:
    t_s: float
    lag: Triple  # filter minus output: corrections not yet passed on (N, E, yaw)
    corrections_seen: Triple  # the filter's running correction sum at the last step


@dataclass(frozen=True)
class OutputEstimate:
    """What the controllers read: the filter's state less the correction still to come."""

    t_s: float
    north_m: float
    east_m: float
    yaw_rad: float  # clockwise from north, (-π, π]
    speed_mps: float  # along the body x axis: the filter's
    lag_m: float  # horizontal distance between the output and the filter's position

    @property
    def vel_ne_mps(self) -> tuple[float, float]:
        """Ground velocity: the rover moves along its heading (model.py)."""
        return (self.speed_mps * math.cos(self.yaw_rad), self.speed_mps * math.sin(self.yaw_rad))


def output_start(status: EstimatorStatus) -> OutputState:
    """The output at the filter's state: nothing to pass on yet."""
    return OutputState(status.t_s, _ZERO, _corrections(status))


def output_step(
    state: OutputState, status: EstimatorStatus, params: OutputParams
) -> tuple[OutputState, OutputEstimate]:
    """One tick: take in the corrections the filter made since `state`, pass on their share."""
    seen = _corrections(status)
    dt_s = max(status.t_s - state.t_s, 0.0)
    tau_s = params.time_constant_s
    keep = math.exp(-dt_s / tau_s) if tau_s > 0.0 else 0.0
    delta = [now - before for now, before in zip(seen, state.corrections_seen, strict=True)]
    delta[2] = wrap_pi(delta[2])
    lag = [(old + d) * keep for old, d in zip(state.lag, delta, strict=True)]
    new = OutputState(status.t_s, (lag[0], lag[1], lag[2]), seen)
    out = OutputEstimate(
        t_s=status.t_s,
        north_m=status.north_m - lag[0],
        east_m=status.east_m - lag[1],
        yaw_rad=wrap_pi(status.yaw_rad - lag[2]),
        speed_mps=status.speed_mps,
        lag_m=math.hypot(lag[0], lag[1]),
    )
    return new, out


def _corrections(status: EstimatorStatus) -> Triple:
    c = status.corrections
    return (c[0], c[1], c[2]) if len(c) == 3 else _ZERO
