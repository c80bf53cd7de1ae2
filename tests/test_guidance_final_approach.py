"""The final approach with its steering frozen near the point (SPEC §6; ArduPilot's Rover stops
steering by the bearing to a destination it has reached).

A unicycle rover with a first-order speed and yaw-rate lag runs the guidance core on a noisy
position, as the filter gives it: inside steer_freeze_radius the yaw-rate command is zero (no
saturation, no pivot), the rover brakes on the distance along its heading and STOPs at rest
abeam of the point, where it passes closest to it.
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass

import pytest

from companion.guidance.core import GuidanceInputs, GuidanceOutput, GuidanceState, step
from companion.guidance.manoeuvre import Manoeuvre, ManoeuvreState, Reason
from companion.guidance.params import GuidanceParams
from companion.params import ParamError, load_named

GP = load_named("tuning/guidance.yaml", GuidanceParams)
MP = GP.manoeuvre
DT_S = 0.02
GOAL = (10.0, 0.0)
SPEED_TAU_S = 0.25  # the speed loop's lag seen on the PyBullet rover (command to speed)
YAW_TAU_S = 0.1


@dataclass
class Rover:
    north_m: float
    east_m: float
    yaw_rad: float
    speed_mps: float
    yaw_rate_radps: float = 0.0

    def advance(self, out: GuidanceOutput) -> None:
        self.speed_mps += (out.speed_cmd_mps - self.speed_mps) * DT_S / SPEED_TAU_S
        self.yaw_rate_radps += (out.yaw_rate_cmd_radps - self.yaw_rate_radps) * DT_S / YAW_TAU_S
        self.yaw_rad += self.yaw_rate_radps * DT_S
        self.north_m += self.speed_mps * math.cos(self.yaw_rad) * DT_S
        self.east_m += self.speed_mps * math.sin(self.yaw_rad) * DT_S


def drive_to_goal(
    rover: Rover,
    params: GuidanceParams,
    noise_m: float = 0.0,
    seed: int = 1,
    jump_at: int | None = None,
    jump_ne_m: tuple[float, float] = (0.0, 0.0),
    steps: int = 600,
) -> list[tuple[GuidanceOutput, Rover]]:
    """Closed loop on the final leg from (0, 0) to GOAL; from step `jump_at` on the estimate is
    off by `jump_ne_m` (a filter correction: the point jumps relative to the rover)."""
    rng = random.Random(seed)
    state = GuidanceState()
    trace = []
    bias = (0.0, 0.0)
    for k in range(steps):
        if k == jump_at:
            bias = jump_ne_m
        vel = (rover.speed_mps * math.cos(rover.yaw_rad), rover.speed_mps * math.sin(rover.yaw_rad))
        inputs = GuidanceInputs(
            position_ne_m=(
                rover.north_m + rng.gauss(0, noise_m),
                rover.east_m + rng.gauss(0, noise_m),
            ),
            yaw_rad=rover.yaw_rad,
            ground_velocity_ne_mps=vel,
            yaw_rate_radps=rover.yaw_rate_radps,
            leg_start_ne_m=(0.0, 0.0),
            leg_end_ne_m=GOAL,
            is_final=True,
            speed_limit_mps=0.5,
        )
        seen = (inputs.position_ne_m[0] + bias[0], inputs.position_ne_m[1] + bias[1])
        inputs = dataclasses.replace(inputs, position_ne_m=seen)
        state, out = step(state, inputs, params, DT_S)
        trace.append((out, dataclasses.replace(rover)))
        if out.manoeuvre is Manoeuvre.STOP:
            break
        rover.advance(out)
    return trace


def offset_rover(lateral_m: float) -> Rover:
    # 0.8 m before the point at the approach speed, a few cm beside the track.
    return Rover(GOAL[0] - 0.8, lateral_m, 0.0, MP.approach_speed_mps)


@pytest.mark.parametrize("lateral_m", [-0.04, 0.02, 0.05])
def test_frozen_approach_holds_heading_and_stops_abeam(lateral_m: float) -> None:
    trace = drive_to_goal(offset_rover(lateral_m), GP, noise_m=0.01, seed=3)
    out, rover = trace[-1]
    assert out.manoeuvre is Manoeuvre.STOP and out.reason is Reason.ARRIVED
    frozen = [o for o, _ in trace if o.steer_frozen]
    assert frozen, "the approach never froze its steering"
    # Inside the radius: no yaw-rate command at all (least of all the ±60°/s clamp), no pivot.
    assert all(o.yaw_rate_cmd_radps == 0.0 for o in frozen)
    assert all(o.manoeuvre is not Manoeuvre.ROTATE for o, _ in trace)
    # At rest, abeam of the point: along the heading within the stop radius plus the noise;
    # beside it, what was left of the offset when the steering froze.
    assert rover.speed_mps <= MP.stopped_speed_mps
    along = (GOAL[0] - rover.north_m) * math.cos(rover.yaw_rad) + (
        GOAL[1] - rover.east_m
    ) * math.sin(rover.yaw_rad)
    assert abs(along) < MP.stop_radius_m + 0.03
    assert math.dist((rover.north_m, rover.east_m), GOAL) < abs(lateral_m) + 0.04


def test_without_the_freeze_a_jump_beside_the_point_pivots() -> None:
    # The control case of the test below: steering at the point to the end, it pivots.
    unfrozen = dataclasses.replace(
        GP, manoeuvre=dataclasses.replace(MP, steer_freeze_radius_m=MP.stop_radius_m + 1e-3)
    )
    trace = drive_to_goal(offset_rover(0.0), GP)
    k_jump = next(k for k, (o, _) in enumerate(trace) if o.steer_frozen) + 2
    trace = drive_to_goal(offset_rover(0.0), unfrozen, jump_at=k_jump, jump_ne_m=(0.0, -0.15))
    assert any(o.manoeuvre is Manoeuvre.ROTATE for o, _ in trace)


def test_without_the_freeze_the_same_approach_saturates_the_yaw_rate() -> None:
    # The radius at its floor (just above stop_radius): L1 steers at the point to the end.
    unfrozen = dataclasses.replace(
        GP, manoeuvre=dataclasses.replace(MP, steer_freeze_radius_m=MP.stop_radius_m + 1e-3)
    )
    trace = drive_to_goal(offset_rover(0.02), unfrozen, noise_m=0.01, seed=3)
    peak = max(abs(o.yaw_rate_cmd_radps) for o, _ in trace)
    assert peak == pytest.approx(MP.max_yaw_rate_radps)


def test_a_goal_jumping_beside_the_rover_gives_no_pivot() -> None:
    # Once frozen, a filter correction puts the rover 0.15 m to the side of the point (seen
    # from the estimate): the rover drives on straight, stops abeam and STOPs there, instead of
    # turning on the spot towards it.
    trace = drive_to_goal(offset_rover(0.0), GP)
    k_jump = next(k for k, (o, _) in enumerate(trace) if o.steer_frozen) + 2
    trace = drive_to_goal(offset_rover(0.0), GP, jump_at=k_jump, jump_ne_m=(0.0, -0.15))
    out, rover = trace[-1]
    assert out.manoeuvre is Manoeuvre.STOP and out.reason is Reason.ARRIVED
    after = [o for o, _ in trace[k_jump:]]
    # The point swung round beside the rover (the control case below pivots on it).
    assert max(abs(o.eta_rad) for o in after) > MP.rotate_exit_rad
    assert all(o.manoeuvre is not Manoeuvre.ROTATE and o.yaw_rate_cmd_radps == 0.0 for o in after)
    assert abs(rover.yaw_rad) < 1e-9 and abs(rover.east_m) < 1e-9
    assert abs(GOAL[0] - rover.north_m) < MP.stop_radius_m + 0.03


def test_stop_waits_for_rest_and_the_point_behind_brakes() -> None:
    base = _near(position_ne_m=(GOAL[0] - 0.1, 0.03))
    st, out = step(GuidanceState(), base, GP, DT_S)
    assert out.manoeuvre is Manoeuvre.APPROACH and out.steer_frozen and not out.braking
    assert out.along_heading_m == pytest.approx(0.1)
    # Abeam of the point, still rolling: brake, no STOP yet (STOP means at rest on the target).
    abeam = dataclasses.replace(base, position_ne_m=(GOAL[0] + 0.01, 0.03))
    st, out = step(st, abeam, GP, DT_S)
    assert out.manoeuvre is Manoeuvre.APPROACH and out.braking and out.speed_cmd_mps == 0.0
    st, out = step(st, dataclasses.replace(abeam, ground_velocity_ne_mps=(0.01, 0.0)), GP, DT_S)
    assert out.manoeuvre is Manoeuvre.STOP and out.reason is Reason.ARRIVED and out.changed
    assert out.distance_to_end_m < MP.stop_exit_radius_m  # so the STOP holds


def test_freeze_ends_with_the_leg_and_far_from_the_point() -> None:
    near = _near()
    st, out = step(GuidanceState(), near, GP, DT_S)
    assert out.steer_frozen
    # Pushed far off (beyond approach_exit_radius): steering again, in MOVE.
    far = dataclasses.replace(near, position_ne_m=(GOAL[0] - 1.0, 0.0))
    _, out = step(st, far, GP, DT_S)
    assert out.manoeuvre is Manoeuvre.MOVE and not out.steer_frozen
    # A new leg from here: not frozen, whatever the distance.
    new_leg = dataclasses.replace(near, leg_start_ne_m=GOAL, leg_end_ne_m=(GOAL[0], 5.0))
    _, out = step(st, new_leg, GP, DT_S)
    assert not out.steer_frozen and out.reason is Reason.NEW_LEG


def test_move_landing_inside_the_radius_freezes_at_once() -> None:
    # An estimate jump carries MOVE from beyond approach_radius to inside steer_freeze_radius
    # in one step, with the point well off the heading: a frozen APPROACH, not a pivot.
    st = GuidanceState(manoeuvre=ManoeuvreState(Manoeuvre.MOVE, Reason.ALIGNED))
    st, out = step(st, _near(position_ne_m=(GOAL[0] - 1.0, 0.0)), GP, DT_S)
    assert out.manoeuvre is Manoeuvre.MOVE
    st, out = step(st, _near(position_ne_m=(GOAL[0] + 0.03, 0.12)), GP, DT_S)
    assert abs(out.eta_rad) > MP.rotate_enter_rad
    assert out.manoeuvre is Manoeuvre.APPROACH and out.reason is Reason.NEAR_FINAL
    assert out.steer_frozen and out.yaw_rate_cmd_radps == 0.0
    assert out.braking and out.speed_cmd_mps == 0.0  # the point is behind: brake to rest


def _near(**kw: object) -> GuidanceInputs:
    base = GuidanceInputs(
        position_ne_m=(GOAL[0] - 0.1, 0.0),
        yaw_rad=0.0,
        ground_velocity_ne_mps=(0.2, 0.0),
        yaw_rate_radps=0.0,
        leg_start_ne_m=(0.0, 0.0),
        leg_end_ne_m=GOAL,
        is_final=True,
        speed_limit_mps=0.5,
    )
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def test_freeze_radius_must_sit_between_stop_and_stop_exit() -> None:
    with pytest.raises(ParamError, match="steer_freeze_radius"):
        dataclasses.replace(MP, steer_freeze_radius_m=MP.stop_radius_m)
    with pytest.raises(ParamError, match="steer_freeze_radius"):
        dataclasses.replace(MP, steer_freeze_radius_m=MP.stop_exit_radius_m)
