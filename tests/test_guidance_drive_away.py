"""L1 sized for the drive a pivot hands over to (guidance core `_planned_speed`, SPEC §6).

At rest L1 would be at its floor, and a pivot ending with the cross-track near the floor would
aim at the capture angle, then swing back as the rover speeds up and L1 grows: an S-turn at
speed (the PyBullet thesis run's 1.52 deg roll on seed 8). In the pivot, and in the MOVE after
it until MOVE's speed is reached, L1 is sized for that speed instead.
"""

from __future__ import annotations

import math

import pytest

from companion.guidance.core import GuidanceInputs, GuidanceState, step
from companion.guidance.l1 import L1Inputs, L1State, l1_distance_m, l1_step
from companion.guidance.manoeuvre import Manoeuvre
from companion.guidance.params import GuidanceParams
from companion.params import load_named

GP = load_named("tuning/guidance.yaml", GuidanceParams)
MP = GP.manoeuvre
DT_S = 0.02
GOAL_NE_M = (10.0, 15.0)  # the thesis scenario's goal, 18 m north-east of home


def _move_speed(eta_rad: float) -> float:
    return MP.cruise_speed_mps * max(MP.turn_speed_floor, math.cos(min(abs(eta_rad), math.pi / 2)))


def test_l1_takes_the_larger_of_ground_and_planned_speed() -> None:
    def l1_at(speed_mps: float, planned_mps: float) -> float:
        inputs = L1Inputs((0.0, 0.0), (speed_mps, 0.0), 0.0, (0.0, 0.0), (20.0, 0.0), planned_mps)
        return l1_step(L1State(), inputs, GP.l1, DT_S)[1].l1_m

    assert l1_at(0.0, 0.0) == pytest.approx(GP.l1.min_distance_m)
    assert l1_at(0.0, 0.5) == pytest.approx(l1_distance_m(GP.l1, 0.5))
    assert l1_at(0.5, 0.2) == pytest.approx(l1_distance_m(GP.l1, 0.5))
    assert l1_distance_m(GP.l1, 0.5) > GP.l1.min_distance_m  # the test means something


def _inputs(pos: tuple[float, float], yaw: float, speed: float) -> GuidanceInputs:
    return GuidanceInputs(
        position_ne_m=pos,
        yaw_rad=yaw,
        ground_velocity_ne_mps=(speed * math.cos(yaw), speed * math.sin(yaw)),
        yaw_rate_radps=0.0,
        leg_start_ne_m=(0.0, 0.0),
        leg_end_ne_m=GOAL_NE_M,
        is_final=True,
        speed_limit_mps=0.5,
    )


def test_pivot_and_drive_away_size_l1_for_move_speed_then_let_go() -> None:
    offset = (0.15, -0.10)  # 0.18 m right of the track at rest
    st, out = step(GuidanceState(), _inputs(offset, math.pi, 0.0), GP, DT_S)
    assert out.manoeuvre is Manoeuvre.ROTATE
    assert out.l1_m == pytest.approx(GP.l1.min_distance_m)  # no pivot yet on the first step
    yaw = math.pi
    while out.manoeuvre is Manoeuvre.ROTATE:
        last_eta = out.eta_rad
        yaw += out.yaw_rate_cmd_radps * DT_S
        st, out = step(st, _inputs(offset, yaw, 0.0), GP, DT_S)
        assert out.l1_m == pytest.approx(l1_distance_m(GP.l1, _move_speed(last_eta)))
    assert out.manoeuvre is Manoeuvre.MOVE
    # Speeding up, below MOVE's speed: still sized for it.
    st, out = step(st, _inputs(offset, yaw, 0.2), GP, DT_S)
    planned = _move_speed(out.eta_rad)
    assert out.l1_m > l1_distance_m(GP.l1, 0.2)
    # Up to speed once: the ground speed sizes L1 again, also if the rover slows later.
    st, out = step(st, _inputs(offset, yaw, planned + 0.01), GP, DT_S)
    st, out = step(st, _inputs(offset, yaw, 0.15), GP, DT_S)
    assert not st.drive_away
    assert out.l1_m == pytest.approx(l1_distance_m(GP.l1, 0.15))
