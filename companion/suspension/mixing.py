"""Leg mixing: how each leg moves pitch, roll and height at the current pose, and the inverse.

The thesis mixes its three loop outputs with hand-set signs (§4.2). Here the signs come from
the kinematics. A rigid chassis moves the corner above wheel i by

    ΔH_i = Δz + x_i·Δθ − y_i·Δφ

(x_i, y_i the contact's place about the centre of mass in body FRD; pitch nose up raises the
front, roll right-down lowers the right), and a hip turned by Δα_i raises its corner by
(∂H_i/∂α) Δα_i with ∂H_i/∂α = −n·∂c_i/∂α, the wheel centre's Jacobian (knee held by its
spring) along the ground normal n. `leg_effectiveness` builds that map at the current pose;
its rows (height, pitch, roll) per unit corner change are the pseudo-inverse of the plate map
above, and each leg's output is its hip-angle target α_i + ΔH_i / (∂H_i/∂α).

`allocate` inverts it, least squares with priorities: the pseudo-inverse gives the corner
changes that move one row and not the others (the smallest, so no leg is asked more than the
chassis needs). Four legs and three rows leave one free direction, the warp w (B w = 0): the
diagonal exchange that follows a twisted ground without moving the chassis. The allocator
uses it to keep every output inside its bounds (here the hip joint range) without disturbing
any row. Priorities, highest first:

1. pitch — the drill overhangs the rear, the CoM sits 0.25 m ahead of the rear axle against a
   0.35 m half track, so pitch has the smallest tip-over margin (the thesis makes pitch the
   rotation to control most, §2.3);
2. roll;
3. the ride-height correction — a height error costs clearance, not stability.

The weight itself is never traded: it is the inner joint loop's feed-forward, and a hip at
its torque limit holds every loop's integrator (`companion.suspension.controller`). Each
level is scaled by the largest factor in [0, 1] that some warp keeps feasible, after the
levels above it are fixed, as PX4's sequential desaturation relaxes thrust before attitude.
`allocate` is generic over 3×4 maps with outputs `offset − lever·x`; the tests also use it
in load space (x = normal loads, outputs = hip torques).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from companion.geometry import Wheel
from companion.suspension.kinematics import LegJacobians

__all__ = ["Allocation", "Effectiveness", "allocate", "leg_effectiveness", "null_vector_3x4"]

_WHEELS = tuple(Wheel)
_BISECTION_STEPS = 40
_MIN_SLOPE_M_PER_RAD = 1e-3


@dataclass(frozen=True)
class Effectiveness:
    """A 3×4 effect of four legs on three chassis rows, and each leg's output from its x_i.

    For `leg_effectiveness`: x = corner height changes (m), rows (height m, pitch rad, roll
    rad), outputs hip-angle targets (rad). In load space: x = normal loads (N), rows (force,
    pitch moment, roll moment), outputs hip torques (N m). Field names follow the latter.
    """

    matrix: np.ndarray  # 3×4: rows per unit of x_i
    lever_m: np.ndarray  # output_i = offset_i − lever_i x_i
    offset_nm: np.ndarray  # output at x = 0
    # The matrix's pseudo-inverse (4×3) and its unit null vector (the warp), when the builder
    # knows them in closed form; `allocate` computes them otherwise.
    inverse: np.ndarray | None = None
    warp: np.ndarray | None = None

    def torques_nm(self, loads_n: np.ndarray) -> np.ndarray:
        return self.offset_nm - self.lever_m * loads_n

    def loads_for_torques(self, torques_nm: np.ndarray) -> np.ndarray:
        return (self.offset_nm - torques_nm) / self.lever_m


def leg_effectiveness(
    jacobians: Mapping[Wheel, LegJacobians],
    contacts_frd_m: Mapping[Wheel, np.ndarray],
    com_frd_m: np.ndarray,
    normal_frd: np.ndarray,
    alpha_rad: Mapping[Wheel, float],
) -> Effectiveness:
    """Corner-height map of the legs at this pose; outputs are hip-angle targets.

    The plate map P (4×3, corner change per unit height, pitch, roll) has full column rank
    for any four corners not on one line, so its pseudo-inverse is B = (PᵀP)⁻¹Pᵀ, B's own
    pseudo-inverse is P itself, and B's null space is Pᵀ's: the warp, here the generalised
    cross product of Pᵀ's three rows. Closed forms of what `allocate` would otherwise get
    from three singular value decompositions per tick."""
    # Python floats for the 4×3 and 3×3 algebra: numpy's per-call cost dwarfs the arithmetic.
    com_x, com_y = float(com_frd_m[0]), float(com_frd_m[1])
    plate = [
        (1.0, float(contacts_frd_m[w][0]) - com_x, -(float(contacts_frd_m[w][1]) - com_y))
        for w in _WHEELS
    ]
    n_x, n_z = float(normal_frd[0]), float(normal_frd[2])
    per_alpha = []
    for w in _WHEELS:
        # −n·∂c/∂α, ∂c/∂α = x_sign·(c_z − h_z, 0, −(c_x − h_x)) (LegJacobians.d_dalpha)
        j = jacobians[w]
        c_x, c_z = float(j.centre_m[0]), float(j.centre_m[2])
        h_x, h_z = float(j.hip_m[0]), float(j.hip_m[2])
        slope = -j.x_sign * (n_x * (c_z - h_z) - n_z * (c_x - h_x))
        # A leg standing straight over its wheel cannot raise its corner by turning: bound
        # the slope so the inverse stays finite (keeping its sign); the joint range then
        # limits it.
        bounded = max(abs(slope), _MIN_SLOPE_M_PER_RAD)
        per_alpha.append(bounded if slope >= 0.0 else -bounded)
    return Effectiveness(
        matrix=_solve_normal_equations(plate),
        lever_m=np.array([-1.0 / v for v in per_alpha]),
        offset_nm=np.array([alpha_rad[w] for w in _WHEELS]),
        inverse=np.array(plate),
        warp=_null_vector(plate),  # Pᵀ's columns are P's rows
    )


def _solve_normal_equations(plate: list[tuple[float, float, float]]) -> np.ndarray:
    """(PᵀP)⁻¹Pᵀ of a full-column-rank 4×3 P, the 3×3 inverse by its adjugate. Written out
    (the sums run over the four rows in order), where comprehensions cost more than the
    arithmetic."""
    r0, r1, r2, r3 = plate
    m = [
        [r0[a] * r0[b] + r1[a] * r1[b] + r2[a] * r2[b] + r3[a] * r3[b] for b in (0, 1, 2)]
        for a in (0, 1, 2)
    ]
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    cof = (
        (m11 * m22 - m12 * m21, m12 * m20 - m10 * m22, m10 * m21 - m11 * m20),
        (m21 * m02 - m22 * m01, m22 * m00 - m20 * m02, m20 * m01 - m21 * m00),
        (m01 * m12 - m02 * m11, m02 * m10 - m00 * m12, m00 * m11 - m01 * m10),
    )
    det = m00 * cof[0][0] + m01 * cof[0][1] + m02 * cof[0][2]
    # m is symmetric, so its inverse is cofᵀ/det = cof/det.
    return np.array([[(c[0] * r[0] + c[1] * r[1] + c[2] * r[2]) / det for r in plate] for c in cof])


def null_vector_3x4(m: np.ndarray) -> np.ndarray:
    """The unit vector w with m·w = 0 of a rank-3 3×4 matrix: w_j = (−1)^j det(m without
    column j), the cofactor expansion that makes each row's dot product a determinant with
    a repeated row."""
    return _null_vector(list(zip(*m.tolist(), strict=True)))


def _null_vector(columns: Sequence[Sequence[float]]) -> np.ndarray:
    """`null_vector_3x4` of the matrix with these four columns (3-vectors), in floats."""
    w = []
    for j in range(4):
        a, b, d = (columns[k] for k in range(4) if k != j)
        det = (
            a[0] * (b[1] * d[2] - b[2] * d[1])
            - b[0] * (a[1] * d[2] - a[2] * d[1])
            + d[0] * (a[1] * b[2] - a[2] * b[1])
        )
        w.append(-det if j % 2 else det)
    norm = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3])
    return np.array([w[0] / norm, w[1] / norm, w[2] / norm, w[3] / norm])


@dataclass(frozen=True)
class Allocation:
    loads_n: np.ndarray  # commanded normal loads, Wheel order
    torques_nm: np.ndarray  # hip torques, Wheel order
    scales: tuple[float, ...]  # achieved fraction of each level, in priority order
    achieved: np.ndarray  # B @ (loads − base): force, pitch, roll actually produced
    saturated: tuple[bool, ...]  # leg at its torque limit, Wheel order


def _warp_interval(
    fixed: Sequence[float], warp: Sequence[float], lo: Sequence[float], hi: Sequence[float]
) -> tuple[float, float] | None:
    """The warp amounts c with lo ≤ fixed + c·warp ≤ hi, or None."""
    c_lo, c_hi = -math.inf, math.inf
    eps = 1e-9
    for x, wv, lo_i, hi_i in zip(fixed, warp, lo, hi, strict=True):
        if abs(wv) < 1e-12:
            if x < lo_i - eps or x > hi_i + eps:
                return None
            continue
        a, b = (lo_i - x) / wv, (hi_i - x) / wv
        if a > b:
            a, b = b, a
        c_lo, c_hi = max(c_lo, a), min(c_hi, b)
    if c_lo > c_hi + eps:
        return None
    return c_lo, max(c_lo, c_hi)


def _plus(x: list[float], s: float, d: list[float]) -> list[float]:
    """x + s·d."""
    return [x_i + s * d_i for x_i, d_i in zip(x, d, strict=True)]


def _four(bound: float | np.ndarray) -> np.ndarray:
    """A bound for each of the four outputs, from one for all or one each."""
    if isinstance(bound, np.ndarray):
        return np.broadcast_to(bound.astype(float), (4,))
    return np.full(4, float(bound))


def allocate(
    eff: Effectiveness,
    base_loads_n: np.ndarray,
    levels: Sequence[np.ndarray],
    output_lo: float | np.ndarray,
    output_hi: float | np.ndarray,
) -> Allocation:
    """x = s_0·base + Σ s_k·B⁺ v_k + c·w with outputs in [lo, hi], s lexicographically max.

    `base_loads_n` is level 0 (the weight feed-forward when x are loads); each entry of
    `levels` is a wanted change of the three rows, in priority order. The outputs are
    `offset − lever·x` (hip torques for loads; the controller also allocates hip-angle targets
    for corner heights through the same form).
    """
    b_mat = eff.matrix
    pinv = np.linalg.pinv(b_mat) if eff.inverse is None else eff.inverse
    warp_v = np.linalg.svd(b_mat)[2][-1] if eff.warp is None else eff.warp
    out_lo = _four(output_lo).tolist()
    out_hi = _four(output_hi).tolist()
    # Python floats for the four outputs: the same IEEE arithmetic as numpy's, without its
    # per-call cost on 4-vectors (bisection steps included).
    offset, lever = eff.offset_nm.tolist(), eff.lever_m.tolist()
    warp = warp_v.tolist()
    # lo ≤ offset − lever·x ≤ hi  →  x between (offset − hi) / lever and (offset − lo) / lever.
    lo, hi = [], []
    for o, lv, o_lo, o_hi in zip(offset, lever, out_lo, out_hi, strict=True):
        a, b = (o - o_hi) / lv, (o - o_lo) / lv
        lo.append(min(a, b))
        hi.append(max(a, b))

    rows = pinv.tolist()  # 4×3
    directions = [np.asarray(base_loads_n, dtype=float).tolist()] + [
        [r[0] * v[0] + r[1] * v[1] + r[2] * v[2] for r in rows]
        for v in (np.asarray(level, dtype=float).tolist() for level in levels)
    ]
    fixed = [0.0] * 4
    if _warp_interval(fixed, warp, lo, hi) is None:
        # Even the leg weight alone is beyond the limit: nothing can be allocated.
        fixed = [min(max(x, lo_i), hi_i) for x, lo_i, hi_i in zip(fixed, lo, hi, strict=True)]
    scales: list[float] = []
    for d in directions:
        if _warp_interval(_plus(fixed, 1.0, d), warp, lo, hi) is not None:
            s = 1.0
        elif _warp_interval(fixed, warp, lo, hi) is None:
            s = 0.0
        else:
            s_ok, s_bad = 0.0, 1.0
            for _ in range(_BISECTION_STEPS):
                mid = 0.5 * (s_ok + s_bad)
                if _warp_interval(_plus(fixed, mid, d), warp, lo, hi) is None:
                    s_bad = mid
                else:
                    s_ok = mid
            s = s_ok
        fixed = _plus(fixed, s, d)
        scales.append(s)
    interval = _warp_interval(fixed, warp, lo, hi)
    c = 0.0 if interval is None else min(max(0.0, interval[0]), interval[1])
    loads = _plus(fixed, c, warp)
    torques = [
        min(max(o - lv * x, o_lo), o_hi)
        for o, lv, x, o_lo, o_hi in zip(offset, lever, loads, out_lo, out_hi, strict=True)
    ]
    spans = [1e-6 * max(abs(o_hi - o_lo), 1e-9) for o_lo, o_hi in zip(out_lo, out_hi, strict=True)]
    saturated = tuple(
        tq <= o_lo + sp or tq >= o_hi - sp
        for tq, o_lo, o_hi, sp in zip(torques, out_lo, out_hi, spans, strict=True)
    )
    achieved = b_mat @ (np.array(loads) - scales[0] * np.array(directions[0]))
    return Allocation(
        loads_n=np.array(loads),
        torques_nm=np.array(torques),
        scales=tuple(scales),
        achieved=achieved,
        saturated=saturated,
    )
