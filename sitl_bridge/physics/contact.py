"""Wheel–soil tangential forces, behind an interface so the law can be swapped.

PyBullet's own friction misbehaves for skid steering (bullet3 issues #2851, #2590; SPEC §13),
so the wheels touch the ground without friction and the plant applies the tangential forces a
`ContactLaw` computes from one wheel's contact state:

- the normal load N (PyBullet's contact normal forces, summed over the wheel's points);
- the slip velocities of the contact point (SPEC §5): s_t along the wheel's heading
  t = σ × n and s_l across it (l = n × t; σ the axle, n the ground normal), the velocity of
  the rim's material point at the contact relative to the ground (s_t = v_t − r ω: negative
  when the wheel spins faster than it travels);
- the wheel centre's travel speed along t.

A law returns the shear force along t at the rim (it loads the wheel's spin), the lateral force
along l at the contact, the compaction resistance along t through the wheel centre (the normal
pressure on a rigid wheel passes through the axle, so it brakes the wheel's travel but not its
spin; Wong, Theory of Ground Vehicles, ch. 2), and the slope of the shear force with respect to
s_t, which the plant needs to integrate the wheel's spin implicitly.

`CoulombLaw` is the thesis' law (SPEC §4, eq. 3.15-3.20): Coulomb friction with the smoothed
sign (2/π) atan(k_s v). A Bekker/Wong–Reece law for loose sand (SPEC §13 lists Wong's dry-sand
set) implements the same `ContactLaw` and replaces it through `make_contact_law`.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

from companion.params.schema import ParamError
from sitl_bridge.params import ContactParams

__all__ = [
    "ContactLaw",
    "CoulombLaw",
    "TyreForces",
    "capped_force",
    "make_contact_law",
    "shear_slope_cap",
    "smooth_sign",
]

_TWO_OVER_PI = 2.0 / math.pi


class TyreForces(NamedTuple):
    """Forces on one wheel from the ground (N), in its contact frame (a NamedTuple: built four
    times per physics step)."""

    shear_n: float  # along t, at the rim: drives the rover, brakes the spin
    lateral_n: float  # along l, at the contact point
    resistance_n: float  # along t, through the wheel centre (negative when travelling forward)
    shear_slope_n_per_mps: float  # −d shear_n / d s_t ≥ 0


class ContactLaw(Protocol):
    def forces(
        self,
        normal_load_n: float,
        slip_longitudinal_mps: float,
        slip_lateral_mps: float,
        travel_speed_mps: float,
    ) -> TyreForces:
        """Tangential forces of one wheel in contact; N > 0."""
        ...


def smooth_sign(k_s_per_mps: float, v_mps: float) -> float:
    """sign(v) ≈ (2/π) atan(k_s v) (thesis eq. 3.16)."""
    return _TWO_OVER_PI * math.atan(k_s_per_mps * v_mps)


class CoulombLaw:
    """F = −μ N (2/π) atan(k_s s) per axis (thesis eq. 3.18-3.20), optionally within the
    friction ellipse (F_t/μ_x N)² + (F_l/μ_y N)² ≤ 1 so that a wheel that spins and slides at
    once does not get full friction in both directions.

    Evaluated four times per physics step: the coefficients are unpacked once here."""

    __slots__ = ("_ellipse", "_k_l", "_k_r", "_k_t", "_mu_l", "_mu_t", "_rr", "params")

    def __init__(self, params: ContactParams) -> None:
        self.params = params
        self._k_t = params.traction_sharpness_s_per_m
        self._k_l = params.lateral_sharpness_s_per_m
        self._k_r = params.resistance_sharpness_s_per_m
        self._mu_t = params.mu_traction
        self._mu_l = params.mu_lateral
        self._rr = params.rolling_resistance
        self._ellipse = params.combine == "ellipse"

    def forces(
        self,
        normal_load_n: float,
        slip_longitudinal_mps: float,
        slip_lateral_mps: float,
        travel_speed_mps: float,
    ) -> TyreForces:
        x_t = self._k_t * slip_longitudinal_mps
        g_t = _TWO_OVER_PI * math.atan(x_t)
        g_l = _TWO_OVER_PI * math.atan(self._k_l * slip_lateral_mps)
        mu_n_t = self._mu_t * normal_load_n
        # d/ds of (2/π) atan(k s) = (2/π) k / (1 + (k s)²)
        slope = mu_n_t * _TWO_OVER_PI * self._k_t / (1.0 + x_t * x_t)
        if self._ellipse:
            norm = math.hypot(g_t, g_l)
            if norm > 1.0:
                g_t, g_l, slope = g_t / norm, g_l / norm, slope / norm
        resistance = (
            -self._rr * normal_load_n * _TWO_OVER_PI * math.atan(self._k_r * travel_speed_mps)
        )
        return TyreForces(-mu_n_t * g_t, -self._mu_l * normal_load_n * g_l, resistance, slope)


def make_contact_law(params: ContactParams) -> ContactLaw:
    if params.law == "coulomb":
        return CoulombLaw(params)
    raise ParamError(f"contact.law = {params.law!r} has no implementation")


def capped_force(force_n: float, slope_cap: float, speed_mps: float) -> float:
    """|F| ≤ slope_cap·|v|: a force that opposes v cannot reverse it within one step."""
    bound = slope_cap * abs(speed_mps)
    if force_n > bound:
        return bound
    return -bound if force_n < -bound else force_n


def shear_slope_cap(base_cap: float, normal_load_n: float, reference_load_n: float) -> float:
    """The cap on the shear's slope against s_t at this normal load.

    A force explicit on the leg is stable while its slope stays under the explicit bound;
    clipped to |F| ≤ cap·|s_t| it turns viscous wherever the law is steeper, i.e. at the small
    slips of rolling. A cap of one value for every wheel would make that viscous shear the
    same for a heavy and a light wheel, where the law's μ N g(k s_t) grows with the load, so
    that no split of the drive torque by load could lower the slip (SPEC §8). The cap scales
    with the load instead, up to `base_cap` (the bound's share left to the shear) at the
    reference load and no further: a larger cap on a heavier wheel gains energy on landing
    (tests/test_physics_drop.py), so the reference sits above the loads of driving."""
    return base_cap * min(normal_load_n / reference_load_n, 1.0)
