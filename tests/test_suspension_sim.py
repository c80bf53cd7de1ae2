"""Acceptance of the suspension and traction cores in the PyBullet rover (issue 7).

A small closed loop drives the plant directly at the companion's 50 Hz: the suspension core
gives the hip torques, a side speed loop gives each side's torque, the traction core splits it
between the wheels. Truth comes from the plant; loads are compared with its contact normal
forces averaged over each control tick (the estimate is one per tick).

The vehicle is `params/vehicle.yaml` with a stiffer knee spring: at the file's 60 N m/rad a
wheel's drive force folds the rear knees (the contact sits 0.35 m below the knee) until the
rover tips backwards even with its hips held, so no suspension law can pass on it. The spring
here (400 N m/rad, rest angle moved so the nominal pose stays the static equilibrium) is the
value this issue proposes for the vehicle file.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from companion.control.skid import SideTorques
from companion.geometry import Wheel
from companion.params import load_named, load_vehicle, replace_value
from companion.params.vehicle import VehicleParams
from companion.suspension import (
    LegState,
    SuspensionInputs,
    SuspensionParams,
    SuspensionSetpoint,
    SuspensionState,
    step,
)
from companion.traction import TractionInputs, TractionParams, TractionState
from companion.traction import step as traction_step
from companion.wire_units import G_MPS2
from sitl_bridge.params import SimParams
from sitl_bridge.physics.plant import PyBulletPlant

pytestmark = pytest.mark.sim

CONTROL_DT_S = 0.02
SPEED_GAIN_NM_PER_MPS = 40.0  # side speed loop of the harness (not under test)
SIDE_TORQUE_MAX_NM = 20.0
ACCEL_MPS2 = 0.5  # speed ramp of the harness


def _vehicle() -> VehicleParams:
    v = load_vehicle()
    v = replace_value(v, "spring.stiffness_nm_per_rad", 400.0)
    return replace_value(v, "spring.rest_angle_deg", 79.2)


@dataclass(frozen=True)
class Sample:
    t_s: float
    pitch_rad: float
    roll_rad: float
    ride_height_m: float
    true_load_n: tuple[float, ...]  # tick average, Wheel order
    est_load_n: tuple[float, ...]
    wheel_torque_nm: tuple[float, ...]
    slip_power_w: float  # Σ |τ/r · s_t| over the wheels: drive power lost to longitudinal slip


# (t) -> (forward speed m/s, yaw rate rad/s about z down) the harness asks for.
Motion = Callable[[float], tuple[float, float]]


def _still(t_s: float) -> tuple[float, float]:
    return 0.0, 0.0


def closed_loop(
    seconds: float,
    motion: Motion = _still,
    suspension: SuspensionParams | None = None,
    traction: TractionParams | None = None,
    sim: SimParams | None = None,
    setpoint: Callable[[float], SuspensionSetpoint] | None = None,
) -> list[Sample]:
    vehicle = _vehicle()
    sim = sim or load_named("sim/sim.yaml", SimParams)
    susp = suspension or load_named("tuning/suspension.yaml", SuspensionParams)
    trac = traction or load_named("tuning/traction.yaml", TractionParams)
    r, c = vehicle.wheel.radius_m, vehicle.half_track_m
    out: list[Sample] = []
    with PyBulletPlant(vehicle, sim, control_rate_hz=1.0 / CONTROL_DT_S) as plant:
        s_state, t_state = SuspensionState(), TractionState()
        wheel_torque = {w: 0.0 for w in Wheel}
        speed_cmd = 0.0
        for _ in range(round(seconds / CONTROL_DT_S)):
            tr = plant.truth()
            legs = {
                w: LegState(
                    tr.legs[w].alpha_rad,
                    tr.legs[w].beta_rad,
                    tr.legs[w].alpha_rate_radps,
                    tr.legs[w].beta_rate_radps,
                )
                for w in Wheel
            }
            sp = setpoint(tr.t_s) if setpoint else SuspensionSetpoint()
            spin = {w: tr.wheels[w].spin_rate_radps for w in Wheel}
            inputs = SuspensionInputs(
                tr.attitude,
                tr.omega_frd_radps,
                legs,
                sp,
                wheel_torque_nm=wheel_torque,
                wheel_spin_radps=spin,
            )
            s_state, s_out = step(s_state, inputs, susp, vehicle, CONTROL_DT_S)

            want_speed, want_yaw_rate = motion(tr.t_s)
            step_v = ACCEL_MPS2 * CONTROL_DT_S
            speed_cmd += max(-step_v, min(step_v, want_speed - speed_cmd))
            side_target = {"left": speed_cmd + c * want_yaw_rate,
                           "right": speed_cmd - c * want_yaw_rate}  # fmt: skip
            side_rim = {
                "left": r * 0.5 * (spin[Wheel.REAR_LEFT] + spin[Wheel.FRONT_LEFT]),
                "right": r * 0.5 * (spin[Wheel.REAR_RIGHT] + spin[Wheel.FRONT_RIGHT]),
            }
            side = {
                k: max(
                    -SIDE_TORQUE_MAX_NM,
                    min(SIDE_TORQUE_MAX_NM, SPEED_GAIN_NM_PER_MPS * (side_target[k] - side_rim[k])),
                )
                for k in side_target
            }
            yaw = tr.attitude.yaw_rad
            v_x = math.cos(yaw) * tr.vel_ned_mps[0] + math.sin(yaw) * tr.vel_ned_mps[1]
            t_state, t_out = traction_step(
                t_state,
                TractionInputs(
                    SideTorques(side["left"], side["right"]),
                    s_out.loads.normal_load_n,
                    spin,
                    v_x,
                    tr.omega_frd_radps[2],
                ),
                trac,
                vehicle,
                CONTROL_DT_S,
            )
            wheel_torque = t_out.wheel_torque_nm

            loads = np.zeros(4)
            slip_w = 0.0
            for _ in range(plant.steps_per_tick):
                plant.step(plant.dt_s, wheel_torque, s_out.leg_torque_nm)
                truth = plant.truth()
                for i, w in enumerate(Wheel):
                    wt = truth.wheels[w]
                    loads[i] += wt.normal_load_n / plant.steps_per_tick
                    # The drive force τ/r times the contact's slip speed is power lost to slip.
                    slip_w += abs(wheel_torque[w] / r * wt.slip_longitudinal_mps)
            out.append(
                Sample(
                    t_s=tr.t_s,
                    pitch_rad=tr.attitude.pitch_rad,
                    roll_rad=tr.attitude.roll_rad,
                    ride_height_m=s_out.status.ride_height_m,
                    true_load_n=tuple(loads),
                    est_load_n=tuple(s_out.loads.normal_load_n[w] for w in Wheel),
                    wheel_torque_nm=tuple(wheel_torque[w] for w in Wheel),
                    slip_power_w=slip_w / plant.steps_per_tick,
                )
            )
    return out


def _between(log: list[Sample], t0: float, t1: float) -> list[Sample]:
    return [s for s in log if t0 <= s.t_s < t1]


def _static_load_n() -> float:
    return _vehicle().total_mass_kg * G_MPS2 / 4.0


def test_drop_reaches_and_holds_the_ride_height_within_3_s() -> None:
    # Dropped from 10 cm with the target 3 cm below the nominal pose (thesis §5: the rover is
    # assembled high, falls, and the height loop settles it within the first 3 s).
    sim = replace_value(load_named("sim/sim.yaml", SimParams), "spawn.drop_height_m", 0.10)
    target = 0.40
    susp = replace_value(load_named("tuning/suspension.yaml", SuspensionParams),
                         "height.target_m", target)  # fmt: skip
    log = closed_loop(5.0, suspension=susp, sim=sim)
    held = _between(log, 3.0, 5.0)
    worst = max(abs(s.ride_height_m - target) for s in held)
    assert worst <= 0.005, f"ride height off by {worst * 1000:.1f} mm after 3 s"
    assert max(abs(s.pitch_rad) for s in held) < math.radians(0.5)


def _thesis_drive(t_s: float) -> tuple[float, float]:
    """Settle, turn on the spot, then cruise at the competition's 0.5 m/s on a gentle arc."""
    if t_s < 2.0:
        return 0.0, 0.0
    if t_s < 4.0:
        return 0.0, -0.3  # counter-clockwise pivot
    return 0.5, -0.05


def test_flat_ground_drive_keeps_pitch_and_roll_within_half_a_degree() -> None:
    log = closed_loop(12.0, motion=_thesis_drive)
    moving = _between(log, 2.0, 12.0)
    pitch = max(abs(s.pitch_rad) for s in moving)
    roll = max(abs(s.roll_rad) for s in moving)
    assert math.degrees(pitch) <= 0.5, f"|pitch| reached {math.degrees(pitch):.2f} deg"
    assert math.degrees(roll) <= 0.5, f"|roll| reached {math.degrees(roll):.2f} deg"


def test_bumps_pitch_rms_is_at_most_a_third_of_the_legs_held() -> None:
    sim = replace_value(load_named("sim/sim.yaml", SimParams), "terrain.kind", "bumps")
    active = load_named("tuning/suspension.yaml", SuspensionParams)
    held = replace_value(active, "mode", "hold")  # hips held at the nominal angle

    def cruise(t_s: float) -> tuple[float, float]:
        return (0.5, 0.0) if t_s >= 1.0 else (0.0, 0.0)

    rms = {}
    for name, params in (("active", active), ("held", held)):
        log = _between(closed_loop(20.0, motion=cruise, suspension=params, sim=sim), 3.0, 20.0)
        pitch = np.array([s.pitch_rad for s in log])
        rms[name] = float(np.sqrt(np.mean(pitch**2)))
    assert rms["held"] > math.radians(0.2)  # the bumps do shake a rover with fixed legs
    assert rms["active"] <= rms["held"] / 3.0, {k: math.degrees(v) for k, v in rms.items()}


def _load_rms_fraction(log: list[Sample]) -> float:
    true = np.array([s.true_load_n for s in log])
    est = np.array([s.est_load_n for s in log])
    return float(np.sqrt(np.mean((true - est) ** 2))) / _static_load_n()


def test_wheel_loads_match_the_contact_forces_on_flat_ground() -> None:
    log = _between(closed_loop(6.0, motion=_thesis_drive), 1.0, 6.0)
    assert _load_rms_fraction(log) <= 0.15


def test_wheel_loads_match_the_contact_forces_on_a_10_degree_slope() -> None:
    # Across the slope (it rises to the east, the rover faces north), legs held at their
    # nominal angles so the chassis lies parallel to the ground: the load moves downhill.
    sim = load_named("sim/sim.yaml", SimParams)
    sim = replace_value(sim, "terrain.kind", "slope")
    sim = replace_value(sim, "terrain.uphill_heading_deg", 90.0)
    held = replace_value(load_named("tuning/suspension.yaml", SuspensionParams), "mode", "hold")
    log = _between(closed_loop(5.0, suspension=held, sim=sim), 2.0, 5.0)
    left = np.mean([s.true_load_n[0] + s.true_load_n[1] for s in log])
    right = np.mean([s.true_load_n[2] + s.true_load_n[3] for s in log])
    assert left > right * 1.3  # uphill is east, the right: the left (downhill) wheels carry more
    assert _load_rms_fraction(log) <= 0.15


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_an_attitude_error_is_corrected_the_right_way(axis: str) -> None:
    # A 2 deg step of the setpoint is a 2 deg error: the legs must tilt the chassis toward it.
    step_rad = math.radians(2.0)

    def setpoint(t_s: float) -> SuspensionSetpoint:
        tilt = step_rad if t_s >= 1.5 else 0.0
        return (
            SuspensionSetpoint(pitch_rad=tilt)
            if axis == "pitch"
            else SuspensionSetpoint(roll_rad=tilt)
        )

    log = closed_loop(4.0, setpoint=setpoint)
    angle = [s.pitch_rad if axis == "pitch" else s.roll_rad for s in log]
    at_step = next(i for i, s in enumerate(log) if s.t_s >= 1.5)
    assert abs(angle[at_step]) < math.radians(0.2)
    # Moving the right way from the first ticks, and there within 2 s.
    assert angle[at_step + 10] > angle[at_step] + math.radians(0.2)
    assert abs(angle[-1] - step_rad) < math.radians(0.25)


def _pivot(t_s: float) -> tuple[float, float]:
    return (0.0, -0.4) if t_s >= 2.0 else (0.0, 0.0)  # counter-clockwise on the spot


def test_a_pivot_shifts_the_wheel_loads_and_traction_follows() -> None:
    # SPEC §8: turning on the spot moves load between the wheels. In this plant the shift is
    # diagonal: each side's wheels are driven one way and braked by the soil's compaction
    # resistance, the two sides opposite, and the mirrored front and rear legs' knees bend
    # under it one way on one diagonal, the other way on the other (wheels 1 and 3 lighten).
    log = closed_loop(6.0, motion=_pivot)
    still, turning = _between(log, 1.0, 2.0), _between(log, 4.0, 6.0)
    true_shift = np.mean([s.true_load_n for s in turning], axis=0) - np.mean(
        [s.true_load_n for s in still], axis=0
    )
    est_shift = np.mean([s.est_load_n for s in turning], axis=0) - np.mean(
        [s.est_load_n for s in still], axis=0
    )
    assert np.all(np.abs(true_shift) / _static_load_n() > 0.03), true_shift
    assert abs(true_shift.sum()) < 0.02 * 4 * _static_load_n()
    # The estimate sees it, on the right wheels and within a third of its size.
    assert np.all(est_shift * true_shift > 0.0), (est_shift, true_shift)
    assert np.all(np.abs(est_shift - true_shift) < np.abs(true_shift) / 3.0), est_shift
    # Traction control lowers the lightened wheels' share of their side's torque below the
    # share their load at rest would give them, and raises their partners'.
    rest_load = np.mean([s.est_load_n for s in still], axis=0)
    torque = np.abs(np.mean([s.wheel_torque_nm for s in turning], axis=0))
    for rear, front in ((0, 1), (3, 2)):  # Wheel order 1, 2, 3, 4: sides (1, 2) and (4, 3)
        share = torque[rear] / (torque[rear] + torque[front])
        rest_share = rest_load[rear] / (rest_load[rear] + rest_load[front])
        lighter_is_rear = true_shift[rear] < 0.0
        assert (share < rest_share) == lighter_is_rear, (share, rest_share)


def test_traction_control_lowers_slip_energy_over_the_thesis_drive() -> None:
    # The same drive twice, traction by load against the equal split. It can only win where
    # the friction a wheel gives at a slip grows with its load (the Coulomb law, and the
    # plant's explicit cap on the shear's slope, sitl_bridge.physics.contact.shear_slope_cap),
    # and where the estimate puts the pivot's load shift on the right wheels.
    energy = {}
    for mode in ("load", "equal"):
        trac = replace_value(load_named("tuning/traction.yaml", TractionParams), "mode", mode)
        log = closed_loop(12.0, motion=_thesis_drive, traction=trac)
        energy[mode] = sum(s.slip_power_w for s in log) * CONTROL_DT_S
    assert energy["load"] < energy["equal"], energy


def test_wheel_loads_on_uneven_ground_show_the_diagonal_the_geometry_cannot() -> None:
    # At rest on the bumps, 5 m from home: the ground is warped, one diagonal carries more.
    # Leg angles and attitude alone would give the even, equal-compliance share; the knee
    # springs see the warp.
    sim = load_named("sim/sim.yaml", SimParams)
    sim = replace_value(sim, "terrain.kind", "bumps")
    sim = replace_value(sim, "spawn.north_m", 5.0)
    log = _between(closed_loop(4.0, sim=sim), 2.0, 4.0)
    true = np.mean([s.true_load_n for s in log], axis=0)
    est = np.mean([s.est_load_n for s in log], axis=0)
    warp_true = true[0] + true[2] - true[1] - true[3]  # diagonals 1-3 against 2-4
    warp_est = est[0] + est[2] - est[1] - est[3]
    assert abs(warp_true) > 0.1 * _static_load_n()
    assert warp_est * warp_true > 0.0
    assert _load_rms_fraction(log) <= 0.15
