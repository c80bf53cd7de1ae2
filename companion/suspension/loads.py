"""Per-wheel normal loads from the leg angles and the attitude: SPEC eq. 3.12 generalised.

Thesis eq. 3.12 balances a rigid chassis on four wheels with a constant wheelbase and track:
N_1 a = N_2 b, N_4 a = N_3 b, Σ N_i = m g. Four contacts and three balance equations leave the
loads statically indeterminate; 3.12 closes the system by symmetry. Here the closure is the
physical one behind that symmetry: the four supports are equally compliant, so the contact
forces are the smallest (in the least-squares sense) that balance the rover. On level ground
with a symmetric pose this gives 3.12 exactly; it holds for four unequal semi-wheelbases e_i,
for a chassis tilted against the ground (the ground plane is fitted through the wheel centres)
and on a slope, where the tangential forces that hold the rover shift load downhill.

The quasi-static balance of SPEC §5 sharpens it. Unknowns are the twelve contact force
components f_i (body FRD). Hard constraints, −Lᵀf = w: the contact forces carry the rover's
weight and inertia (Σ f_i = m·s with s the specific force) with no moment about the centre of
mass. Measurements, Jᵀf = τ + w_s, one row per joint: the knee spring torque (from β), the
hip torque last commanded, and the wheel torque (its contact's longitudinal force τ_w / r),
each weighted by its uncertainty. The equal-compliance closure stays as a weak prior so the
lateral forces, which no joint sees, remain determined.

A wheel on the ground only presses on it: the balance is solved with every normal force
n·f_i ≥ 0 (an active set, `solve`), so a measurement that is off (a wheel torque that goes into
the wheel's spin-up, a hip's gearbox friction) can shift load between the diagonals but never
make one negative, and Σ N stays the weight.

The longitudinal contact force is not the drive force alone. On soil the normal pressure on
the rim passes through the axle (Wong, Theory of Ground Vehicles, ch. 2), so its horizontal
part, the compaction resistance R = −ρ N sign(v), brakes the wheel's travel but not its spin:
the wheel torque balances the shear only, τ = r (f·t − R), and R acts on the leg at the wheel
centre, not at the contact. On a pivot R is as large as the drive force (each side's wheels
travel against it while the skid needs little torque), so leaving it out puts the knee
springs' reading on the wrong loads. The direction of travel comes from the wheel encoders.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from companion.frames import Euler
from companion.geometry import Wheel
from companion.params.schema import defaults
from companion.params.vehicle import VehicleParams
from companion.suspension.kinematics import (
    LegState,
    PoseGeometry,
    gravity_torques_nm,
    knee_spring_torque_nm,
    pose_geometry,
    specific_force_at_rest_frd_mps2,
)
from companion.suspension.params import LoadParams

__all__ = ["LoadEstimate", "LoadInputs", "estimate_loads", "geometric_loads", "travel_sign"]

Vec3 = tuple[float, float, float]

_WHEELS = tuple(Wheel)
_EYE3 = np.eye(3)
_EYE12 = np.eye(12)
_ZERO12 = np.zeros(12)
# The force-balance rows of A (SPEC §5): Σ f_i, the identity on each wheel's block.
_FORCE_ROWS = np.zeros((6, 12))
for _i in range(4):
    _FORCE_ROWS[0:3, 3 * _i : 3 * _i + 3] = _EYE3
_TWO_OVER_PI = 2.0 / math.pi


def smooth_sign(k_s_per_mps: float, v_mps: float) -> float:
    """sign(v) ≈ (2/π) atan(k_s v) (thesis eq. 3.16)."""
    return _TWO_OVER_PI * math.atan(k_s_per_mps * v_mps)


@dataclass(frozen=True)
class LoadInputs:
    legs: Mapping[Wheel, LegState]
    attitude: Euler  # from the autopilot (ATTITUDE) or the companion's estimate
    specific_force_frd_mps2: Vec3 | None = None  # accelerometer, low-passed by the caller
    hip_torque_nm: Mapping[Wheel, float] | None = None  # last commanded, + drives α up
    wheel_torque_nm: Mapping[Wheel, float] | None = None  # last commanded, + forward
    wheel_spin_radps: Mapping[Wheel, float] | None = None  # encoders, + rolling forward


@dataclass(frozen=True)
class LoadEstimate:
    normal_load_n: dict[Wheel, float]  # along the ground normal, ≥ 0 means pressing
    longitudinal_force_n: dict[Wheel, float]  # along each wheel's heading on the ground
    ground_normal_frd: Vec3
    ride_height_m: float
    measurement_rows: int  # joint and wheel rows that entered the balance

    def share(self, wheel: Wheel) -> float:
        """This wheel's fraction of the total normal load."""
        total = sum(self.normal_load_n.values())
        return self.normal_load_n[wheel] / total if total > 0.0 else 0.25


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def travel_sign(
    params: LoadParams,
    radius_m: float,
    spin_radps: float | None,
    torque_nm: float | None,
    normal_load_n: float,
) -> float:
    """The smoothed sign of a wheel's travel, which the compaction resistance opposes: from
    its encoder when there is one; else from its torque against the resistance's own, ρ N r
    (on a cruise the drive torque balances it, on a pivot each side's torque exceeds it in
    the direction the side travels); 0 with neither."""
    if spin_radps is not None:
        return smooth_sign(params.resistance_sharpness_s_per_m, radius_m * spin_radps)
    resistance_nm = params.rolling_resistance * normal_load_n * radius_m
    if torque_nm is None or resistance_nm <= 0.0:
        return 0.0
    return max(-1.0, min(1.0, torque_nm / resistance_nm))


def _kkt_solve(
    hessian: np.ndarray, gradient: np.ndarray, a_mat: np.ndarray, b_vec: np.ndarray, n: np.ndarray
) -> np.ndarray:
    """The least-squares contact forces under the balance, each wheel pressing (n·f ≥ 0).

    A primal active set over the four inequalities: a wheel whose normal force comes out
    negative is taken off the ground (its whole contact force zero: no friction without
    load) and the balance solved again on the others, so Σ N stays the weight. Two wheels
    off the ground would be a rover tipping, which no quasi-static estimate describes:
    at most one is lifted, the rest is clipped and the total kept.

    The KKT matrix [[H, Cᵀ], [C, 0]] is filled in place, C the balance rows and, for a
    lifted wheel, the three rows holding its force at zero."""
    lifted: list[int] = []
    while True:
        k = 6 + 3 * len(lifted)
        kkt = np.zeros((12 + k, 12 + k))
        kkt[:12, :12] = hessian
        kkt[:12, 12:18] = a_mat.T
        kkt[12:18, :12] = a_mat
        for j, i in enumerate(lifted):
            row = 18 + 3 * j
            kkt[row : row + 3, 3 * i : 3 * i + 3] = _EYE3
            kkt[3 * i : 3 * i + 3, row : row + 3] = _EYE3
        rhs = np.zeros(12 + k)
        rhs[:12] = gradient
        rhs[12:18] = b_vec
        f = np.linalg.solve(kkt, rhs)[:12].reshape(4, 3)
        normal = f @ n
        worst = int(np.argmin(normal))
        if normal[worst] >= 0.0:
            return f
        if lifted:
            total = float(normal.sum())
            clipped = np.maximum(normal, 0.0)
            scale = total / float(clipped.sum()) if clipped.sum() > 0.0 else 0.0
            return f + np.outer(clipped * scale - normal, n)
        lifted.append(worst)


def _accumulate(
    h: list[float],
    gz: list[float],
    r0: float,
    r1: float,
    r2: float,
    value: float,
    sigma: float,
) -> None:
    """Add one soft row r·f = value (± sigma) to a wheel's normal-equation block: h += r rᵀ,
    gz += r·value, both over sigma²."""
    a0, a1, a2 = r0 / sigma, r1 / sigma, r2 / sigma
    z = value / sigma
    gz[0] += a0 * z
    gz[1] += a1 * z
    gz[2] += a2 * z
    # Written out, row-major; r rᵀ is symmetric (a·b = b·a exactly in floating point).
    p01, p02, p12 = a0 * a1, a0 * a2, a1 * a2
    h[0] += a0 * a0
    h[1] += p01
    h[2] += p02
    h[3] += p01
    h[4] += a1 * a1
    h[5] += p12
    h[6] += p02
    h[7] += p12
    h[8] += a2 * a2


def estimate_loads(
    vehicle: VehicleParams,
    params: LoadParams,
    inputs: LoadInputs,
    geometry: PoseGeometry | None = None,
) -> LoadEstimate:
    """The wheel loads of SPEC §5's balance; `geometry` is `pose_geometry(vehicle,
    inputs.legs)` when the caller has it already (the suspension core does, each tick)."""
    return _estimate(vehicle, params, inputs, geometry)[0]


def _estimate(
    vehicle: VehicleParams,
    params: LoadParams,
    inputs: LoadInputs,
    geometry: PoseGeometry | None,
) -> tuple[LoadEstimate, np.ndarray, list[float] | None]:
    """The estimate; the closure's normal loads (equal compliance, no measurement rows) on
    the same specific force: what `geometric_loads` gives when that force is gravity's; and
    the legs' own weight on their hips (`gravity_torques_nm`, Wheel order) when the
    measurement rows needed it (else None), for the suspension core's feed-forward."""
    geo = pose_geometry(vehicle, inputs.legs) if geometry is None else geometry
    jacs = geo.jacobians
    n = geo.plane.normal_frd
    t = geo.tangent_frd
    com = geo.com_frd_m
    if params.use_accelerometer and inputs.specific_force_frd_mps2 is not None:
        s = np.array(inputs.specific_force_frd_mps2)
    else:
        s = np.array(specific_force_at_rest_frd_mps2(inputs.attitude))
    mass = vehicle.total_mass_kg
    contacts = geo.contacts_frd_m

    # Hard constraints A f = b: force and moment balance of the whole rover (SPEC §5, −Lᵀf = w).
    # The force rows are the same every tick; each moment block is skew(p_i − com), set
    # element by element (a few floats, where building and placing 3×3 arrays costs more).
    a_mat = _FORCE_ROWS.copy()
    com_x, com_y, com_z = com.tolist()
    for i, w in enumerate(_WHEELS):
        p_x, p_y, p_z = contacts[w].tolist()
        r0, r1, r2 = p_x - com_x, p_y - com_y, p_z - com_z
        c = 3 * i
        a_mat[3, c + 1], a_mat[3, c + 2] = -r2, r1
        a_mat[4, c], a_mat[4, c + 2] = r2, -r0
        a_mat[5, c], a_mat[5, c + 1] = -r1, r0
    s0, s1, s2 = s.tolist()
    b_vec = np.array([mass * s0, mass * s1, mass * s2, 0.0, 0.0, 0.0])

    # The closure alone (equal compliance) bounds what a wheel torque can say: a wheel driven
    # past μ N r spins up and pushes with about its grip (and its motor, at full duty, no
    # longer gives the torque asked), so the row takes τ within ±μ N r. Unbounded, it would
    # tell traction control that the wheel it loads most is the heaviest, and the two would
    # feed each other; left out, the knee the drive force bends would read as load. A pivot's
    # start asks several times the grip.
    closure = _kkt_solve(_EYE12, _ZERO12, a_mat, b_vec, n)
    closure_n = closure @ n
    drive_limit_nm = {
        w: params.friction_coefficient * max(0.0, float(closure_n[i])) * vehicle.wheel.radius_m
        for i, w in enumerate(_WHEELS)
    }

    # Soft rows (Jᵀf = τ + w_s), each divided by its standard deviation. Every row acts on
    # one wheel's force alone, so the normal equations are block diagonal: per wheel a 3×3
    # block Σ r rᵀ and a gradient Σ r z over its rows, accumulated in Python floats (a
    # dozen 3-vectors a tick, where numpy's per-call cost would dwarf the arithmetic).
    beta_lo = vehicle.end_stop.beta_min_rad + params.end_stop_margin_rad
    beta_hi = vehicle.end_stop.beta_max_rad - params.end_stop_margin_rad
    radius = vehicle.wheel.radius_m
    use_knees = params.use_knee_springs
    use_hips = params.use_hip_torques and inputs.hip_torque_nm is not None
    use_wheels = params.use_wheel_torques and inputs.wheel_torque_nm is not None
    n0, n1, n2 = float(n[0]), float(n[1]), float(n[2])
    t0, t2 = float(t[0]), float(t[2])  # the tangent has no y component (t = n × ŷ)
    neg_s = -s
    row_count = 0
    hip_gravity: list[float] = []  # filled when the rows below are
    blocks: list[tuple[int, list[float], list[float]]] = []  # wheel, Σ r rᵀ (row-major), Σ r z
    for i, w in enumerate(_WHEELS) if (use_knees or use_hips or use_wheels) else ():
        leg = inputs.legs[w]
        jac = jacs[w]
        hip_g, knee_g = gravity_torques_nm(vehicle, jac, neg_s)
        hip_gravity.append(hip_g)
        # Compaction resistance R t = −ρ g (n·f) t, g the smoothed sign of the wheel's travel,
        # acting at the centre c: a joint row J(p)·f gains (J(c) − J(p))·t · R, and the spin
        # balance sees the shear f·t − R (module docstring).
        g = travel_sign(
            params,
            radius,
            None if inputs.wheel_spin_radps is None else inputs.wheel_spin_radps[w],
            None if inputs.wheel_torque_nm is None else inputs.wheel_torque_nm[w],
            max(0.0, float(closure_n[i])),
        )
        rr = -params.rolling_resistance * g
        res0, res1, res2 = rr * n0, rr * n1, rr * n2  # R = resist · f
        # A point carried by the leg moves with α as x_sign·(z − h_z, 0, −(x − h_x)) and with
        # β as −x_sign·(z − k_z, 0, −(x − k_x)) (LegJacobians.d_dalpha, d_dbeta); between
        # the centre c and the contact p the pivot cancels.
        xs = jac.x_sign
        px, pz = float(contacts[w][0]), float(contacts[w][2])
        cx, cz = float(jac.centre_m[0]), float(jac.centre_m[2])
        along = xs * ((cz - pz) * t0 - (cx - px) * t2)  # (J_α(c) − J_α(p))·t = −(J_β(c) − J_β(p))·t
        h = [0.0] * 9
        gz = [0.0] * 3
        if use_knees and beta_lo < leg.beta_rad < beta_hi:
            # Knee statics: contact moment + lower-link weight + spring = 0.
            kx, kz = float(jac.knee_m[0]), float(jac.knee_m[2])
            q = -along
            tau_spring = knee_spring_torque_nm(vehicle, leg)
            _accumulate(
                h,
                gz,
                -xs * (pz - kz) + q * res0,
                q * res1,
                xs * (px - kx) + q * res2,
                -tau_spring - knee_g,
                params.knee_sigma_nm,
            )
            row_count += 1
        if use_hips and inputs.hip_torque_nm is not None:
            hx, hz = float(jac.hip_m[0]), float(jac.hip_m[2])
            _accumulate(
                h,
                gz,
                xs * (pz - hz) + along * res0,
                along * res1,
                -xs * (px - hx) + along * res2,
                -inputs.hip_torque_nm[w] - hip_g,
                params.hip_sigma_nm,
            )
            row_count += 1
        if use_wheels and inputs.wheel_torque_nm is not None:
            # Wheel spin balance: drive torque = r × shear, the shear f·t − R.
            limit = drive_limit_nm[w]
            tau = max(-limit, min(limit, inputs.wheel_torque_nm[w]))
            _accumulate(
                h,
                gz,
                (t0 - res0) * radius,
                -res1 * radius,
                (t2 - res2) * radius,
                tau,
                params.wheel_sigma_nm,
            )
            row_count += 1
        blocks.append((i, h, gz))

    if row_count:
        hessian = np.eye(12) / params.prior_sigma_n**2
        gradient = np.zeros(12)
        for i, h, gz in blocks:
            k = slice(3 * i, 3 * i + 3)
            hessian[k, k] += np.array(h).reshape(3, 3)
            gradient[k] = gz
        forces = _kkt_solve(hessian, gradient, a_mat, b_vec, n)
    else:
        # No measurement: the prior's scale cancels and the estimate is the closure itself.
        forces = closure

    normal = forces @ n
    longitudinal = forces @ t
    estimate = LoadEstimate(
        normal_load_n={w: float(normal[i]) for i, w in enumerate(_WHEELS)},
        longitudinal_force_n={w: float(longitudinal[i]) for i, w in enumerate(_WHEELS)},
        ground_normal_frd=(float(n[0]), float(n[1]), float(n[2])),
        ride_height_m=geo.plane.ride_height_m,
        measurement_rows=row_count,
    )
    return estimate, closure_n, hip_gravity or None


def geometric_loads(
    vehicle: VehicleParams,
    legs: Mapping[Wheel, LegState],
    attitude: Euler,
    geometry: PoseGeometry | None = None,
) -> LoadEstimate:
    """Loads from leg angles and attitude alone (the generalised eq. 3.12)."""
    return estimate_loads(
        vehicle, _CLOSURE_ONLY, LoadInputs(legs=legs, attitude=attitude), geometry
    )


# Without measurement rows the prior's scale cancels: only the closure remains. Made once:
# the suspension core asks `geometric_loads` every tick when it balances the accelerometer.
_CLOSURE_ONLY = dataclasses.replace(
    defaults(LoadParams),
    use_knee_springs=False,
    use_hip_torques=False,
    use_wheel_torques=False,
    use_accelerometer=False,
)
