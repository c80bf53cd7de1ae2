"""Benchmark figures in the PyBullet rover: suspension on bumps, traction split, physics speed.

The suspension and traction comparisons close the companion's cores (`companion.suspension`,
`companion.traction`) around `sitl_bridge.physics.plant.PyBulletPlant` at 50 Hz, the way the
suspension acceptance tests do: a side speed loop (the harness, not under test) gives each
side's torque, traction splits it, the suspension core gives the hip torques. Each comparison
is the same run twice with one setting changed: suspension `mode` active against `hold` (hips
held at the nominal angle), traction `mode` load against equal.

The vehicle is `params/vehicle.yaml` as it is, the plant `params/sim/sim.yaml` with only the
terrain changed where a comparison asks for it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from companion.control.skid import SideTorques
from companion.geometry import Wheel
from companion.params import load_named, load_vehicle, replace_value
from companion.suspension import (
    LegState,
    SuspensionInputs,
    SuspensionParams,
    SuspensionSetpoint,
    SuspensionState,
)
from companion.suspension import step as suspension_step
from companion.traction import TractionInputs, TractionParams, TractionState
from companion.traction import step as traction_step
from sitl_bridge.params import SimParams
from sitl_bridge.physics.bench import physics_realtime_factor
from sitl_bridge.physics.plant import PyBulletPlant

__all__ = ["physics_rtf", "suspension", "traction"]

CONTROL_DT_S = 0.02
SPEED_GAIN_NM_PER_MPS = 40.0  # the harness' side speed loop, as the acceptance tests use
SIDE_TORQUE_MAX_NM = 20.0
ACCEL_MPS2 = 0.5
CRUISE_MPS = 0.5
PHYSICS_REPEATS = 3
ROLLING_MPS = 0.05  # below this a wheel counts as standing: its slip ratio is undefined

Motion = Callable[[float], tuple[float, float]]  # t -> (speed m/s, yaw rate rad/s, FRD z)


@dataclass(frozen=True)
class _Log:
    t_s: np.ndarray
    pitch_rad: np.ndarray
    slip_power_w: np.ndarray  # Σ |τ/r · s_t|: drive power lost to longitudinal slip
    slip_ratio: np.ndarray  # mean |r ω - v| / max(|r ω|, |v|) over the four wheels


def _closed_loop(
    seconds: float,
    motion: Motion,
    susp: SuspensionParams,
    trac: TractionParams,
    sim: SimParams,
) -> _Log:
    vehicle = load_vehicle()
    r, c = vehicle.wheel.radius_m, vehicle.half_track_m
    ts, pitch, slip_p, slip_r = [], [], [], []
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
            spin = {w: tr.wheels[w].spin_rate_radps for w in Wheel}
            inputs = SuspensionInputs(
                tr.attitude,
                tr.omega_frd_radps,
                legs,
                SuspensionSetpoint(),
                wheel_torque_nm=wheel_torque,
                wheel_spin_radps=spin,
            )
            s_state, s_out = suspension_step(s_state, inputs, susp, vehicle, CONTROL_DT_S)
            want_v, want_w = motion(tr.t_s)
            dv = ACCEL_MPS2 * CONTROL_DT_S
            speed_cmd += max(-dv, min(dv, want_v - speed_cmd))
            # FRD, ω clockwise-positive: the left side is the outer one of a right turn
            target = {True: speed_cmd + c * want_w, False: speed_cmd - c * want_w}
            side: dict[bool, float] = {}
            for left in (True, False):
                rim = r * float(np.mean([spin[w] for w in Wheel if w.is_left == left]))
                demand = SPEED_GAIN_NM_PER_MPS * (target[left] - rim)
                side[left] = max(-SIDE_TORQUE_MAX_NM, min(SIDE_TORQUE_MAX_NM, demand))
            yaw = tr.attitude.yaw_rad
            v_x = math.cos(yaw) * tr.vel_ned_mps[0] + math.sin(yaw) * tr.vel_ned_mps[1]
            t_state, t_out = traction_step(
                t_state,
                TractionInputs(
                    SideTorques(side[True], side[False]),
                    s_out.loads.normal_load_n,
                    spin,
                    v_x,
                    tr.omega_frd_radps[2],
                ),
                trac,
                vehicle,
                CONTROL_DT_S,
            )
            wheel_torque = dict(t_out.wheel_torque_nm)
            power, ratio = 0.0, 0.0
            for _ in range(plant.steps_per_tick):
                plant.step(plant.dt_s, wheel_torque, s_out.leg_torque_nm)
                truth = plant.truth()
                for w in Wheel:
                    wt = truth.wheels[w]
                    power += abs(wheel_torque[w] / r * wt.slip_longitudinal_mps)
                    # The contact point moves at v - r ω along the heading (WheelTruth), so
                    # the slip ratio (r ω - v) / max(|r ω|, |v|) is -s_t over that scale.
                    rim = r * wt.spin_rate_radps
                    scale = max(abs(rim), abs(rim + wt.slip_longitudinal_mps))
                    if scale > ROLLING_MPS and wt.normal_load_n > 0.0:
                        ratio += abs(wt.slip_longitudinal_mps) / scale
            ts.append(tr.t_s)
            pitch.append(tr.attitude.pitch_rad)
            slip_p.append(power / plant.steps_per_tick)
            slip_r.append(ratio / (4 * plant.steps_per_tick))
    return _Log(np.array(ts), np.array(pitch), np.array(slip_p), np.array(slip_r))


def suspension(quick: bool) -> dict[str, object]:
    """Pitch RMS on the bumps terrain, active suspension against legs held (issue 7)."""
    seconds = 8.0 if quick else 20.0
    sim = replace_value(load_named("sim/sim.yaml", SimParams), "terrain.kind", "bumps")
    active = load_named("tuning/suspension.yaml", SuspensionParams)
    trac = load_named("tuning/traction.yaml", TractionParams)
    out: dict[str, object] = {}
    rms = {}
    for name, params in (("active", active), ("passive", replace_value(active, "mode", "hold"))):
        log = _closed_loop(seconds, _cruise, params, trac, sim)
        window = log.pitch_rad[log.t_s >= 3.0]  # after the drop and the start
        rms[name] = math.degrees(float(np.sqrt(np.mean(window**2))))
        out[f"{name}_max_abs_pitch_deg"] = math.degrees(float(np.max(np.abs(window))))
    out["active_rms_pitch_deg"] = rms["active"]
    out["passive_rms_pitch_deg"] = rms["passive"]
    out["ratio"] = rms["active"] / rms["passive"] if rms["passive"] > 0.0 else None
    out["drive_s"] = seconds
    return out


def _cruise(t_s: float) -> tuple[float, float]:
    return (CRUISE_MPS, 0.0) if t_s >= 1.0 else (0.0, 0.0)


def _thesis_drive(t_s: float) -> tuple[float, float]:
    """Settle, pivot counter-clockwise on the spot, then cruise on a gentle arc."""
    if t_s < 2.0:
        return 0.0, 0.0
    if t_s < 4.0:
        return 0.0, -0.3
    return CRUISE_MPS, -0.05


def traction(quick: bool) -> dict[str, object]:
    """Slip energy and mean slip ratio, load-proportional split against equal, flat ground."""
    seconds = 6.0 if quick else 12.0
    sim = load_named("sim/sim.yaml", SimParams)
    susp = load_named("tuning/suspension.yaml", SuspensionParams)
    base = load_named("tuning/traction.yaml", TractionParams)
    out: dict[str, object] = {}
    for mode in ("load", "equal"):
        log = _closed_loop(seconds, _thesis_drive, susp, replace_value(base, "mode", mode), sim)
        moving = log.t_s >= 2.0
        out[f"{mode}_slip_energy_j"] = float(np.sum(log.slip_power_w) * CONTROL_DT_S)
        out[f"{mode}_mean_slip_ratio"] = float(np.mean(log.slip_ratio[moving]))
    equal = float(out["equal_slip_energy_j"])  # type: ignore[arg-type]
    out["energy_ratio"] = float(out["load_slip_energy_j"]) / equal if equal > 0 else None  # type: ignore[arg-type]
    out["drive_s"] = seconds
    return out


def physics_rtf(quick: bool) -> tuple[float, float]:
    """The PyBullet rover alone (`sitl_bridge.physics.bench`), open-loop straight drive:
    (best, median) of `PHYSICS_REPEATS` runs. On a shared machine the best run is the one the
    other processes disturbed least, the closest to what the plant itself costs."""
    runs = sorted(physics_realtime_factor(5.0 if quick else 20.0) for _ in range(PHYSICS_REPEATS))
    return runs[-1], runs[len(runs) // 2]
