"""The PID (SPEC §6): anti-windup, derivative on measurement, filter, slew, bumpless transfer."""

from __future__ import annotations

import dataclasses
import math

import pytest

from companion.control.pid import PidConfig, PidState, pid_step, transfer

DT = 0.02
BASE = PidConfig(
    kp=2.0,
    ki=4.0,
    kd=0.0,
    ff=0.0,
    ff_static=0.0,
    ff_static_band=1.0,
    output_min=-10.0,
    output_max=10.0,
    integrator_limit=8.0,
    d_cutoff_hz=0.0,
    slew_per_s=0.0,
)


def test_proportional_integral_and_feed_forward_add_up() -> None:
    cfg = dataclasses.replace(BASE, ff=0.5, ff_static=1.0, ff_static_band=0.1)
    _, out = pid_step(PidState(), 1.0, 0.25, cfg, DT)
    assert out.p == pytest.approx(2.0 * 0.75)
    assert out.i == pytest.approx(4.0 * 0.75 * DT)
    assert out.ff == pytest.approx(0.5 + math.tanh(10.0))
    assert out.output == pytest.approx(out.p + out.i + out.ff)


def test_anti_windup_bounds_the_integral_under_saturation() -> None:
    # The plant cannot follow (measurement stuck at 0) while the setpoint asks for a lot.
    st = PidState()
    outs = []
    for _ in range(5000):
        st, out = pid_step(st, 4.0, 0.0, BASE, DT)
        outs.append(out)
    assert outs[-1].output == BASE.output_max and outs[-1].saturated
    # clamping: the integrator stopped when the output hit the limit, far below its own clamp
    assert st.integrator == pytest.approx(BASE.output_max - BASE.kp * 4.0)
    # and so it recovers at once when the error reverses
    st, out = pid_step(st, -1.0, 0.0, BASE, DT)
    assert out.output < 0.0
    # without the output limit in the way the integrator still stops at its own clamp
    wide = dataclasses.replace(BASE, output_min=-1e6, output_max=1e6)
    st = PidState()
    for _ in range(5000):
        st, _ = pid_step(st, 4.0, 0.0, wide, DT)
    assert st.integrator == wide.integrator_limit


def test_derivative_on_measurement_gives_no_kick_on_a_setpoint_step() -> None:
    cfg = dataclasses.replace(BASE, ki=0.0, kd=3.0)
    st, before = pid_step(PidState(), 0.0, 0.5, cfg, DT)
    st, after = pid_step(st, 2.0, 0.5, cfg, DT)  # setpoint jumps by 2, measurement still
    assert after.d == 0.0
    assert after.output - before.output == pytest.approx(cfg.kp * 2.0)


def test_derivative_filter_settles_to_the_measured_slope() -> None:
    cfg = dataclasses.replace(
        BASE, ki=0.0, kp=0.0, kd=0.5, d_cutoff_hz=5.0, output_min=-100.0, output_max=100.0
    )
    st = PidState()
    slope = 3.0
    first = None
    for k in range(200):
        st, out = pid_step(st, 0.0, slope * k * DT, cfg, DT)
        if k == 1:
            first = out.d
    assert out.d == pytest.approx(-cfg.kd * slope, rel=1e-9)
    assert first is not None and abs(first) < abs(cfg.kd * slope)  # filtered: no instant jump
    alpha = 1.0 - math.exp(-2.0 * math.pi * 5.0 * DT)
    assert first == pytest.approx(-cfg.kd * slope * alpha)


def test_slew_limit() -> None:
    cfg = dataclasses.replace(BASE, slew_per_s=50.0)
    st = PidState()
    last = 0.0
    for _ in range(8):
        st, out = pid_step(st, 5.0, 0.0, cfg, DT)
        assert abs(out.output - last) <= 50.0 * DT + 1e-12
        last = out.output
    assert out.saturated and last == pytest.approx(8 * 50.0 * DT)


def test_bumpless_transfer_between_gain_sets() -> None:
    a = dataclasses.replace(BASE, kp=1.0, ki=2.0, ff=0.3)
    b = dataclasses.replace(BASE, kp=6.0, ki=0.5, ff=1.2, kd=0.4)
    st = PidState()
    for k in range(100):
        st, out_a = pid_step(st, 1.0, 0.6 + 0.001 * k, a, DT)
    moved = transfer(st, b)
    _, out_b = pid_step(moved, 1.0, 0.6 + 0.1, b, DT)
    # only one step of the measurement ramp and of integration separates the outputs
    assert out_b.output == pytest.approx(out_a.output, abs=b.kp * 0.001 + b.ki * 0.4 * DT + 1e-9)
    # without the transfer the gain change would kick the output
    _, kicked = pid_step(st, 1.0, 0.6 + 0.1, b, DT)
    assert abs(kicked.output - out_a.output) > 1.0


def test_bad_steps_are_refused() -> None:
    with pytest.raises(ValueError, match="dt_s"):
        pid_step(PidState(), 0.0, 0.0, BASE, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        pid_step(PidState(), math.nan, 0.0, BASE, DT)
    with pytest.raises(ValueError, match="output_min"):
        dataclasses.replace(BASE, output_min=10.5)
    with pytest.raises(ValueError, match="ki"):
        dataclasses.replace(BASE, ki=-1.0)


def test_equal_limits_hold_the_output_and_the_integrator() -> None:
    # A loop whose share of the mixer is taken is given equal limits: held, not winding.
    held = dataclasses.replace(BASE, output_min=0.0, output_max=0.0)
    st = PidState()
    for _ in range(500):
        st, out = pid_step(st, 4.0, 0.0, held, DT)
        assert out.output == 0.0 and out.saturated
    assert st.integrator == 0.0


def test_held_integrator_unwinds_but_does_not_grow() -> None:
    st, _ = pid_step(PidState(), 1.0, 0.0, BASE, DT)
    grown = st.integrator
    assert grown > 0.0
    held, out = pid_step(st, 1.0, 0.0, BASE, DT, hold_integrator=True)
    assert held.integrator == grown and out.i == grown  # the error pushes up: held
    back, _ = pid_step(st, -1.0, 0.0, BASE, DT, hold_integrator=True)
    assert 0.0 <= back.integrator < grown  # towards zero it still moves
    crossing, _ = pid_step(st, -3.0, 0.0, BASE, DT, hold_integrator=True)
    assert crossing.integrator == 0.0  # but not past it
