"""The suspension core's closed forms against the general routines they stand in for.

Per tick the core fits the ground plane, inverts the 3×4 leg-mixing map and finds its warp
in closed form, and reads the geometric loads off the load estimate's own closure instead of
solving the balance again. Each is checked here against the numerically general routine
(least squares, SVD pseudo-inverse, the scaled-prior solve) over seeded random poses, and
the core's outputs against a reference step that recomputes everything the general way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from companion.frames import Euler, rotation_from_euler
from companion.geometry import Wheel
from companion.params import defaults, load_vehicle
from companion.suspension import (
    LoadInputs,
    SuspensionInputs,
    SuspensionParams,
    SuspensionState,
    estimate_loads,
    geometric_loads,
    step,
)
from companion.suspension.kinematics import (
    LegState,
    ground_plane,
    ground_tangent_frd,
    leg_jacobians,
    pose_geometry,
    specific_force_at_rest_frd_mps2,
)
from companion.suspension.loads import _kkt_solve, _skew
from companion.suspension.mixing import Effectiveness, allocate, leg_effectiveness, null_vector_3x4
from companion.wire_units import G_MPS2

VEHICLE = load_vehicle()
TOL = 1e-9  # what a change of float order may move, in the quantity's own unit


def _random_poses(seed: int, count: int) -> list[tuple[dict[Wheel, LegState], Euler]]:
    rng = np.random.default_rng(seed)
    leg = VEHICLE.leg
    out = []
    for _ in range(count):
        legs = {
            w: LegState(
                float(rng.uniform(leg.alpha_min_rad + 0.1, leg.alpha_max_rad - 0.1)),
                float(rng.uniform(math.radians(40.0), math.radians(100.0))),
                float(rng.normal(0.0, 0.5)),
                float(rng.normal(0.0, 0.5)),
            )
            for w in Wheel
        }
        attitude = Euler(float(rng.normal(0.0, 0.15)), float(rng.normal(0.0, 0.15)), 0.0)
        out.append((legs, attitude))
    return out


POSES = _random_poses(3, 60)


@pytest.mark.parametrize("k", range(0, 60, 6))
def test_ground_plane_closed_form_is_the_least_squares_fit(k: int) -> None:
    legs, _ = POSES[k]
    jacs = {w: leg_jacobians(VEHICLE, w, legs[w]) for w in Wheel}
    plane = ground_plane(VEHICLE, jacs)
    centres = np.array([jacs[w].centre_m for w in Wheel])
    design = np.column_stack([np.ones(4), centres[:, 0], centres[:, 1]])
    _, a1, a2 = np.linalg.lstsq(design, centres[:, 2], rcond=None)[0]
    normal = np.array([a1, a2, -1.0]) / math.sqrt(a1 * a1 + a2 * a2 + 1.0)
    assert np.max(np.abs(plane.normal_frd - normal)) < 1e-12
    height = float(-normal @ centres.mean(axis=0)) + VEHICLE.wheel.radius_m
    assert plane.ride_height_m == pytest.approx(height, abs=1e-12)
    tangent = np.cross(normal, [0.0, 1.0, 0.0])
    assert np.max(np.abs(ground_tangent_frd(normal) - tangent / np.linalg.norm(tangent))) < 1e-15


def test_null_vector_of_a_3x4_matrix() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = rng.normal(size=(3, 4))
        w = null_vector_3x4(m)
        assert np.linalg.norm(w) == pytest.approx(1.0, abs=1e-14)
        assert np.max(np.abs(m @ w)) < 1e-12
        svd = np.linalg.svd(m)[2][-1]
        assert min(np.max(np.abs(w - svd)), np.max(np.abs(w + svd))) < 1e-10  # up to sign


@pytest.mark.parametrize("k", range(60))
def test_mixing_inverse_and_warp_are_the_svd_ones(k: int) -> None:
    legs, _ = POSES[k]
    geo = pose_geometry(VEHICLE, legs)
    alpha = {w: legs[w].alpha_rad for w in Wheel}
    eff = leg_effectiveness(
        geo.jacobians, geo.contacts_frd_m, geo.com_frd_m, geo.plane.normal_frd, alpha
    )
    assert eff.inverse is not None and eff.warp is not None
    plate = eff.inverse
    assert np.max(np.abs(eff.matrix - np.linalg.pinv(plate))) < 1e-12
    assert np.max(np.abs(eff.inverse - np.linalg.pinv(eff.matrix))) < 1e-12
    assert np.max(np.abs(eff.matrix @ eff.warp)) < 1e-12
    # The allocation is the one the SVD's inverse and warp give, and does not depend on the
    # sign of the warp (SVD picks either) beyond the tolerance its interval test allows:
    # warp amounts within 1e-9 of feasible count as feasible, which moves an output by at
    # most 1e-9·|lever·warp|.
    general = Effectiveness(eff.matrix, eff.lever_m, eff.offset_nm)
    flipped = dataclasses.replace(eff, warp=-eff.warp)
    rng = np.random.default_rng(k)
    levels = [rng.normal(0.0, s, 3) for s in (0.05, 0.1, 0.1)]
    margin = math.radians(3.0)
    lo, hi = VEHICLE.leg.alpha_min_rad + margin, VEHICLE.leg.alpha_max_rad - margin
    a = allocate(eff, np.zeros(4), levels, lo, hi)
    b = allocate(general, np.zeros(4), levels, lo, hi)
    assert np.max(np.abs(a.torques_nm - b.torques_nm)) < 1e-12
    assert a.scales == pytest.approx(b.scales, abs=1e-12)
    c = allocate(flipped, np.zeros(4), levels, lo, hi)
    bound = 1e-9 * float(np.max(np.abs(eff.lever_m * eff.warp))) + 1e-12
    assert np.max(np.abs(a.torques_nm - c.torques_nm)) <= bound


def _scaled_prior_closure(legs: dict[Wheel, LegState], attitude: Euler) -> np.ndarray:
    """The geometric loads as they were solved before: the balance with the prior's Hessian
    I/σ², no measurement rows."""
    geo = pose_geometry(VEHICLE, legs)
    s = np.array(specific_force_at_rest_frd_mps2(attitude))
    a_mat = np.zeros((6, 12))
    for i, w in enumerate(Wheel):
        a_mat[0:3, 3 * i : 3 * i + 3] = np.eye(3)
        a_mat[3:6, 3 * i : 3 * i + 3] = _skew(geo.contacts_frd_m[w] - geo.com_frd_m)
    b_vec = np.concatenate([VEHICLE.total_mass_kg * s, np.zeros(3)])
    sigma = defaults(SuspensionParams).loads.prior_sigma_n
    forces = _kkt_solve(np.eye(12) / sigma**2, np.zeros(12), a_mat, b_vec, geo.plane.normal_frd)
    return forces @ geo.plane.normal_frd


@pytest.mark.parametrize("k", range(0, 60, 3))
def test_geometric_loads_are_the_closure_of_the_scaled_prior(k: int) -> None:
    legs, attitude = POSES[k]
    loads = geometric_loads(VEHICLE, legs, attitude)
    expected = _scaled_prior_closure(legs, attitude)
    got = np.array([loads.normal_load_n[w] for w in Wheel])
    assert np.max(np.abs(got - expected)) < TOL
    assert sum(got) > 0.0


@pytest.mark.parametrize("k", range(0, 60, 4))
def test_estimate_with_the_tick_geometry_is_the_estimate_without(k: int) -> None:
    legs, attitude = POSES[k]
    params = defaults(SuspensionParams).loads
    rng = np.random.default_rng(100 + k)
    inputs = LoadInputs(
        legs,
        attitude,
        hip_torque_nm={w: float(rng.normal(-30.0, 10.0)) for w in Wheel},
        wheel_torque_nm={w: float(rng.normal(0.0, 5.0)) for w in Wheel},
        wheel_spin_radps={w: float(rng.normal(0.0, 2.0)) for w in Wheel},
    )
    a = estimate_loads(VEHICLE, params, inputs)
    b = estimate_loads(VEHICLE, params, inputs, pose_geometry(VEHICLE, legs))
    assert a == b


def test_step_uses_the_geometric_loads_it_would_compute_itself() -> None:
    """The feed-forward's loads are `geometric_loads` whether the step reads them off its own
    estimate (gravity alone) or solves them apart (accelerometer in the balance)."""
    base = defaults(SuspensionParams)
    accel = dataclasses.replace(base, loads=dataclasses.replace(base.loads, use_accelerometer=True))
    for legs, attitude in POSES[:20]:
        static = geometric_loads(VEHICLE, legs, attitude)
        for params, force in ((base, None), (accel, (0.5, -0.2, -9.6))):
            inputs = SuspensionInputs(
                attitude, (0.0, 0.0, 0.0), legs, specific_force_frd_mps2=force
            )
            _, out = step(SuspensionState(), inputs, params, VEHICLE, 0.02)
            for w in Wheel:
                assert out.status.commanded_load_n[w] == pytest.approx(
                    static.normal_load_n[w], abs=TOL
                )


def test_specific_force_at_rest_is_the_rotated_gravity() -> None:
    """Rᵀ·(0, 0, −g) in floats equals the matrix product on the frames module's rotation."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        attitude = Euler(*(float(a) for a in rng.uniform(-math.pi, math.pi, 3)))
        expected = rotation_from_euler(attitude).T @ np.array([0.0, 0.0, -G_MPS2])
        got = specific_force_at_rest_frd_mps2(attitude)
        assert np.max(np.abs(np.array(got) - expected)) <= 1e-12
