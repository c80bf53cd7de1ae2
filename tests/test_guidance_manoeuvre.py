"""Manoeuvre state machine and guidance core (SPEC §6): transitions, hysteresis, commands."""

from __future__ import annotations

import dataclasses
import math
import random
from pathlib import Path

import pytest
import yaml

from companion.guidance.core import GuidanceInputs, GuidanceState, step
from companion.guidance.manoeuvre import Manoeuvre, ManoeuvreState, Reason, next_manoeuvre
from companion.guidance.params import GuidanceParams, ManoeuvreParams
from companion.params import ParamError, load_named

GP = load_named("tuning/guidance.yaml", GuidanceParams)
MP = GP.manoeuvre
DEG = math.pi / 180.0
EXIT_DEG = MP.rotate_exit_rad / DEG
ENTER_DEG = MP.rotate_enter_rad / DEG


def nm(
    state: ManoeuvreState, eta_deg: float, d: float, final: bool = True, new_leg: bool = False
) -> ManoeuvreState:
    return next_manoeuvre(state, eta_deg * DEG, d, final, new_leg, MP)


def test_start_rotates_the_short_way_then_moves() -> None:
    s = nm(ManoeuvreState(), -123.7, 18.0)
    assert s.manoeuvre is Manoeuvre.ROTATE and s.reason is Reason.START
    assert s.rotate_sign == -1.0  # counter-clockwise
    s = nm(s, -(EXIT_DEG + 1.0), 18.0)
    assert s.manoeuvre is Manoeuvre.ROTATE
    s = nm(s, -(EXIT_DEG - 1.0), 18.0)
    assert s.manoeuvre is Manoeuvre.MOVE and s.reason is Reason.ALIGNED
    assert s.transitions == 2  # the start counts as one


def test_rotate_hysteresis_between_exit_and_enter() -> None:
    s = nm(ManoeuvreState(), 10.0, 18.0)
    assert s.manoeuvre is Manoeuvre.MOVE
    span = ENTER_DEG - EXIT_DEG
    between = (EXIT_DEG + 0.2 * span, EXIT_DEG + 0.8 * span, -(ENTER_DEG - 1.0), EXIT_DEG + 1.0)
    for eta in between:  # between rotate_exit and rotate_enter: keep driving
        s = nm(s, eta, 18.0)
        assert s.manoeuvre is Manoeuvre.MOVE
    s = nm(s, ENTER_DEG + 5.0, 18.0)
    assert s.manoeuvre is Manoeuvre.ROTATE and s.reason is Reason.HEADING_ERROR
    assert s.rotate_sign == 1.0
    s = nm(s, EXIT_DEG + 1.0, 18.0)
    assert s.manoeuvre is Manoeuvre.ROTATE  # not yet below rotate_exit


def test_rotate_keeps_its_direction_through_180() -> None:
    s = nm(ManoeuvreState(), 179.0, 5.0)
    assert s.rotate_sign == 1.0
    s = nm(s, -179.0, 5.0)  # noise across ±180°
    assert s.manoeuvre is Manoeuvre.ROTATE and s.rotate_sign == 1.0


def test_approach_and_stop_with_hysteresis() -> None:
    s = nm(ManoeuvreState(), 0.0, 5.0)
    s = nm(s, 0.0, MP.approach_radius_m - 0.01)
    assert s.manoeuvre is Manoeuvre.APPROACH and s.reason is Reason.NEAR_FINAL
    s = nm(s, 0.0, MP.approach_radius_m + 0.01)  # inside the hysteresis band
    assert s.manoeuvre is Manoeuvre.APPROACH
    s = nm(s, 0.0, MP.approach_exit_radius_m + 0.01)
    assert s.manoeuvre is Manoeuvre.MOVE and s.reason is Reason.LEFT_APPROACH
    s = nm(s, 0.0, MP.approach_radius_m - 0.01)
    s = nm(s, 0.0, MP.stop_radius_m - 0.001)
    assert s.manoeuvre is Manoeuvre.STOP and s.reason is Reason.ARRIVED
    s = nm(s, 120.0, MP.stop_exit_radius_m - 0.01)  # nudged, even facing away: stay stopped
    assert s.manoeuvre is Manoeuvre.STOP
    s = nm(s, 120.0, MP.stop_exit_radius_m + 0.01)
    assert s.manoeuvre is Manoeuvre.ROTATE and s.reason is Reason.PUSHED_AWAY


def test_no_chatter_under_noise_at_a_boundary() -> None:
    rng = random.Random(7)
    s = nm(ManoeuvreState(), 0.0, 3.0)
    s = nm(s, 0.0, MP.approach_radius_m - 0.05)
    count = s.transitions
    for _ in range(2000):  # distance jitters ±5 cm around the approach radius, η ±25° off 60°
        d = MP.approach_radius_m + rng.uniform(-0.05, 0.05)
        s = nm(s, 60.0 + rng.uniform(-25.0, 25.0), d)
    assert s.manoeuvre is Manoeuvre.APPROACH and s.transitions == count


def test_intermediate_points_never_approach_or_stop() -> None:
    s = nm(ManoeuvreState(), 0.0, 0.01, final=False)
    assert s.manoeuvre is Manoeuvre.MOVE
    s = nm(s, 0.0, 0.001, final=False)
    assert s.manoeuvre is Manoeuvre.MOVE


def test_new_leg_re_evaluates() -> None:
    s = nm(ManoeuvreState(), 0.0, 10.0)
    s = nm(s, 80.0, 10.0, new_leg=True)  # a corner of 80°: pivot (≥ rotate_exit from a fresh start)
    assert s.manoeuvre is Manoeuvre.ROTATE and s.reason is Reason.NEW_LEG


def test_manoeuvre_params_refuse_crossed_thresholds() -> None:
    with pytest.raises(ParamError, match="rotate_exit"):
        dataclasses.replace(MP, rotate_exit_rad=2.0)
    with pytest.raises(ParamError, match="stop_radius"):
        dataclasses.replace(MP, stop_radius_m=0.7)
    with pytest.raises(ParamError, match="approach_speed"):
        dataclasses.replace(MP, approach_speed_mps=0.6, cruise_speed_mps=0.5)


def inputs(**kw: object) -> GuidanceInputs:
    base = dict(
        position_ne_m=(0.0, 0.0),
        yaw_rad=0.0,
        ground_velocity_ne_mps=(0.0, 0.0),
        yaw_rate_radps=0.0,
        leg_start_ne_m=(0.0, 0.0),
        leg_end_ne_m=(20.0, 0.0),
        is_final=True,
        speed_limit_mps=0.5,
    )
    base.update(kw)
    return GuidanceInputs(**base)  # type: ignore[arg-type]


def test_core_commands_per_manoeuvre() -> None:
    st, out = step(GuidanceState(), inputs(yaw_rad=math.pi), GP, 0.02)
    assert out.manoeuvre is Manoeuvre.ROTATE and out.changed
    assert out.speed_cmd_mps == 0.0
    assert abs(out.yaw_rate_cmd_radps) == pytest.approx(MP.rotate_rate_radps)
    st, out = step(st, inputs(yaw_rad=0.0), GP, 0.02)
    assert out.manoeuvre is Manoeuvre.MOVE and out.changed
    assert out.speed_cmd_mps == pytest.approx(MP.cruise_speed_mps)
    st, out = step(st, inputs(yaw_rad=0.0, speed_limit_mps=0.2), GP, 0.02)
    assert out.speed_cmd_mps == pytest.approx(0.2) and not out.changed
    # pointing 50° off the path: slowed by cos η
    st, out = step(st, inputs(yaw_rad=50 * DEG, ground_velocity_ne_mps=(0.0, 0.0)), GP, 0.02)
    assert out.speed_cmd_mps == pytest.approx(MP.cruise_speed_mps * math.cos(out.eta_rad))
    assert abs(out.yaw_rate_cmd_radps) <= MP.max_yaw_rate_radps


def test_rotate_brakes_before_it_turns() -> None:
    # Rolling at 0.5 m/s when a sharp corner comes: no pivot until the rover has stopped.
    moving = inputs(yaw_rad=0.0, ground_velocity_ne_mps=(0.5, 0.0), leg_end_ne_m=(0.0, -20.0))
    _, out = step(GuidanceState(), moving, GP, 0.02)
    assert out.manoeuvre is Manoeuvre.ROTATE and out.braking
    assert out.speed_cmd_mps == 0.0 and out.yaw_rate_cmd_radps == 0.0
    _, out = step(
        GuidanceState(), dataclasses.replace(moving, ground_velocity_ne_mps=(0.0, 0.0)), GP, 0.02
    )
    assert not out.braking and out.yaw_rate_cmd_radps == pytest.approx(-MP.rotate_rate_radps)


def test_approach_speed_follows_the_braking_profile() -> None:
    st = GuidanceState()
    speeds = []
    for d in (0.55, 0.4, 0.25, 0.1, 0.03):
        st, out = step(st, inputs(position_ne_m=(20.0 - d, 0.0)), GP, 0.02)
        assert out.manoeuvre is Manoeuvre.APPROACH
        expect = min(
            MP.approach_speed_mps,
            max(
                MP.approach_min_speed_mps,
                math.sqrt(2 * MP.approach_decel_mps2 * (d - MP.stop_radius_m)),
            ),
        )
        assert out.speed_cmd_mps == pytest.approx(expect)
        speeds.append(out.speed_cmd_mps)
    assert speeds == sorted(speeds, reverse=True)


def test_core_refuses_bad_inputs() -> None:
    with pytest.raises(ValueError, match="dt_s"):
        step(GuidanceState(), inputs(), GP, 0.0)
    with pytest.raises(ValueError, match="speed_limit_mps"):
        step(GuidanceState(), inputs(speed_limit_mps=-1.0), GP, 0.02)
    with pytest.raises(ValueError, match="position_ne_m"):
        step(GuidanceState(), inputs(position_ne_m=(math.nan, 0.0)), GP, 0.02)
    with pytest.raises(ValueError, match="yaw_rad"):
        step(GuidanceState(), inputs(yaw_rad=math.inf), GP, 0.02)


def test_guidance_params_load_with_degrees_converted() -> None:
    raw = yaml.safe_load((Path(__file__).parents[1] / "params/tuning/guidance.yaml").read_text())
    assert MP.rotate_exit_rad == pytest.approx(raw["manoeuvre"]["rotate_exit_deg"] * DEG)
    assert MP.rotate_rate_radps == pytest.approx(raw["manoeuvre"]["rotate_rate_degps"] * DEG)
    assert isinstance(MP, ManoeuvreParams)
