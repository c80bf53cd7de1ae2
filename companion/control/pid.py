"""The PID every loop uses, as a pure function over a frozen state (SPEC §6).

    u = FF·r + F_s·tanh(r / r_s) + Kp·e + I + D,   e = r − y

- a feed-forward in two parts: proportional to the setpoint, and a Coulomb-friction term
  F_s·tanh(r / r_s) that supplies the break-away effort a skid-steer needs before it moves or
  turns at all (SPEC §4: sliding friction does not fade with speed), smoothed over r_s so a
  setpoint near zero does not chatter;

- integral with anti-windup by clamping: the integrator never winds past the point where the
  output reaches its limit in the direction the error pushes, and is bounded by its own limit;
  a caller may also hold it (`hold_integrator`): it then only shrinks towards zero, never
  grows, as ArduPilot's PID `limit` flag lets the I term shrink but not grow;
- derivative on the measurement (−Kd·dy/dt), so a setpoint step gives no kick, through a
  first-order low-pass filter (discretised exactly: α = 1 − exp(−2π f_c dt));
- output limits and a slew limit on the output (per second);
- bumpless transfer when the gains change (gain scheduling by manoeuvre): the integrator is
  re-seeded so the new gains would have produced the last output from the last inputs
  (`transfer`).

Units are the caller's: for the speed loop e is m/s and u is µs of PWM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PidConfig", "PidOutput", "PidState", "feed_forward", "pid_step", "transfer"]


@dataclass(frozen=True)
class PidConfig:
    kp: float
    ki: float  # per second of integrated error
    kd: float  # times seconds
    ff: float  # feed-forward on the setpoint
    ff_static: float  # Coulomb feed-forward F_s, reached for |setpoint| >> ff_static_band
    ff_static_band: float  # r_s of tanh(r / r_s); must be positive
    output_min: float
    output_max: float
    integrator_limit: float  # |I| never exceeds this
    d_cutoff_hz: float  # low-pass on the derivative; 0 = no filter
    slew_per_s: float  # largest output change per second; 0 = unlimited

    def __post_init__(self) -> None:
        # Equal limits are allowed: a loop whose actuator share is taken by another (the
        # mixer's priority) is held at that one value, and its integrator does not wind.
        if not self.output_min <= self.output_max:
            raise ValueError(
                f"PID output_min {self.output_min} must not be above {self.output_max}"
            )
        if not self.ff_static_band > 0.0:
            raise ValueError(f"PID ff_static_band must be positive, got {self.ff_static_band}")
        for name in (
            "kp",
            "ki",
            "kd",
            "ff_static",
            "integrator_limit",
            "d_cutoff_hz",
            "slew_per_s",
        ):
            if getattr(self, name) < 0.0:
                raise ValueError(f"PID {name} must not be negative, got {getattr(self, name)}")


@dataclass(frozen=True)
class PidState:
    integrator: float = 0.0
    slope: float = 0.0  # low-pass filtered dy/dt of the measurement
    last_setpoint: float = 0.0
    last_measurement: float | None = None
    last_output: float | None = None


@dataclass(frozen=True)
class PidOutput:
    output: float
    p: float
    i: float
    d: float
    ff: float
    saturated: bool  # the output was clipped by the limits or the slew limit


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def feed_forward(config: PidConfig, setpoint: float) -> float:
    return config.ff * setpoint + config.ff_static * math.tanh(setpoint / config.ff_static_band)


def pid_step(
    state: PidState,
    setpoint: float,
    measurement: float,
    config: PidConfig,
    dt_s: float,
    hold_integrator: bool = False,
) -> tuple[PidState, PidOutput]:
    if not dt_s > 0.0:
        raise ValueError(f"PID step: dt_s must be positive, got {dt_s}")
    if not (math.isfinite(setpoint) and math.isfinite(measurement)):
        raise ValueError(f"PID step: setpoint {setpoint} / measurement {measurement} not finite")
    c = config
    error = setpoint - measurement
    p = c.kp * error
    ff = feed_forward(c, setpoint)

    # Derivative on the measurement: a setpoint step does not reach it.
    slope = state.slope
    if state.last_measurement is not None:
        raw = (measurement - state.last_measurement) / dt_s
        alpha = 1.0
        if c.d_cutoff_hz > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * c.d_cutoff_hz * dt_s)
        slope += alpha * (raw - slope)
    d = -c.kd * slope

    lo, hi = c.output_min, c.output_max
    if c.slew_per_s > 0.0:
        # A fresh PID starts from a zero output (the actuator at neutral).
        last = 0.0 if state.last_output is None else state.last_output
        step_max = c.slew_per_s * dt_s
        lo = max(lo, last - step_max)
        hi = min(hi, last + step_max)
        if lo > hi:  # the limits moved away faster than the slew allows: follow the limits
            lo = hi = _clip(last, c.output_min, c.output_max)

    # Clamping anti-windup: integrate, but not past the point where the output reaches the
    # limit in the direction the error pushes; an integrator already beyond it is held, not
    # pulled back (that is the proportional term's saturation, not windup).
    integrator = state.integrator
    candidate = _clip(integrator + c.ki * error * dt_s, -c.integrator_limit, c.integrator_limit)
    rest = ff + p + d
    if error > 0.0 and rest + candidate > hi:
        candidate = min(candidate, max(integrator, hi - rest))
    elif error < 0.0 and rest + candidate < lo:
        candidate = max(candidate, min(integrator, lo - rest))
    if hold_integrator:
        # Held by the caller (conditional integration): it may shrink towards zero, not grow.
        if candidate * integrator < 0.0:
            candidate = 0.0
        elif abs(candidate) > abs(integrator):
            candidate = integrator
    integrator = candidate
    raw_out = ff + p + integrator + d
    out = _clip(raw_out, lo, hi)
    saturated = out != raw_out or (out >= hi and error > 0.0) or (out <= lo and error < 0.0)
    return (
        PidState(integrator, slope, setpoint, measurement, out),
        PidOutput(out, p, integrator, d, ff, saturated),
    )


def transfer(state: PidState, new: PidConfig) -> PidState:
    """Re-seed the integrator so the `new` gains give the last output for the last inputs.

    Evaluated at the setpoint and measurement of the last step, so only the change of gains is
    absorbed: a setpoint that changes at the same moment still acts through P and FF, as it
    would without a gain change. If the integrator limit of `new` cannot absorb the whole
    difference, the output moves by the remainder, as little as the limits allow.
    """
    if state.last_output is None or state.last_measurement is None:
        return state
    error = state.last_setpoint - state.last_measurement
    target = _clip(state.last_output, new.output_min, new.output_max)
    held = feed_forward(new, state.last_setpoint) + new.kp * error - new.kd * state.slope
    integrator = _clip(target - held, -new.integrator_limit, new.integrator_limit)
    return PidState(
        integrator, state.slope, state.last_setpoint, state.last_measurement, state.last_output
    )
