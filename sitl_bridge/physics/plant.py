"""The PyBullet multibody rover as a bridge `Plant` (`sitl_bridge.plant`).

Per physics step (`step`), from the state the last step left:
1. hips: the leg motors' torques, with their back-EMF slope made implicit through PyBullet's
   velocity motor (target ω + τ/b, gain b·dt/(I + b·dt), force cap at the current limit), so a
   step of milliseconds stays stable against a damping of b/I ≈ 1000 1/s;
2. knees: torsion spring and damper, and the stiff, damped end stops at β_min/β_max
   (`params/vehicle.yaml`), as torques from the joint state (explicit dampers are capped at
   `explicit_damping_limit`·I/dt, the stability bound of an explicit step);
3. wheels: for each wheel in contact, the contact law's tangential forces from the normal
   load and the contact point's slip (`sitl_bridge.physics.contact`), the spin integrated
   implicitly with the motor (`sitl_bridge.physics.spin`), forces and motor reaction applied to
   the lower link; on the link's side each force's slope is capped at the explicit bound
   (below the cap a force is viscous; the shear's cap grows with the wheel's load);
4. one `stepSimulation`, then one batch read of the state (joint states, lower-link states,
   contact points, base) that serves `truth()` and the next step.

The torques in are what `sitl_bridge.motor.motor_output` gives at the rates `truth()` last
reported, i.e. at the start of the step; the plant adds each motor's back-EMF slope over the
step (`physics.implicit_motor_slope`), which is what lets it run at a few milliseconds.

Known limit: at the sharpness that gives a plausible slip ratio on the flat, the thesis'
smoothed Coulomb law is viscous at low sliding speed, so a rover braked by its motors creeps
downhill (about 3 cm/s on 3°, 19 cm/s on 10°); a slip-ratio or shear-displacement law holds.

Frames: NED/FRD at the boundary, ENU/FLU inside (`sitl_bridge.physics.enu`). Signs in
`truth()`: wheel spin positive rolling forward; slip_longitudinal = s_t = v_t − r ω (negative
when driving, SPEC §5); slip_lateral positive toward body FRD +y (right).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import pybullet as p

from companion.clock import steps_per_tick
from companion.frames import Euler
from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from sitl_bridge.params import SimParams
from sitl_bridge.physics.contact import ContactLaw, capped_force, make_contact_law, shear_slope_cap
from sitl_bridge.physics.contact_state import WheelContactState, wheel_contacts
from sitl_bridge.physics.spin import (
    motor_current_limit_torque_nm,
    motor_slope_nms_per_rad,
    spin_step,
)
from sitl_bridge.physics.terrain import Terrain, make_terrain
from sitl_bridge.physics.urdf import link_inertias
from sitl_bridge.physics.world import STANDARD_GRAVITY_MPS2, World, build_world
from sitl_bridge.plant import LegTruth, PlantTruth, WheelTruth

__all__ = ["PyBulletPlant"]

Vec3 = tuple[float, float, float]
_T = TypeVar("_T")
_FAR_TARGET = 100.0  # current-limited hip: aim this many limit-speeds away so the cap binds


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


_new = object.__new__


def _frozen(cls: type[_T], **fields: Any) -> _T:
    """A frozen dataclass instance built without its generated __init__, which sets every
    field through object.__setattr__ and costs three times as much; `truth()` builds nine of
    them per physics step. Same object, same equality (tests compare it with the __init__)."""
    obj = _new(cls)
    obj.__dict__.update(fields)
    return obj


def _euler_from_enu_flu(m: Any) -> Euler:
    """`companion.frames.euler_from_rotation` of R_ned_frd = T R_enu_flu F, from PyBullet's
    row-major R_enu_flu without building the matrix (same formulas; a test holds them equal)."""
    sp = max(-1.0, min(1.0, m[6]))  # -R_ned_frd[2, 0]
    pitch = math.asin(sp)
    if abs(sp) > 1.0 - 1e-12:
        return _frozen(Euler, roll_rad=0.0, pitch_rad=pitch, yaw_rad=math.atan2(m[4], -m[1]))
    return _frozen(
        Euler, roll_rad=math.atan2(m[7], m[8]), pitch_rad=pitch, yaw_rad=math.atan2(m[0], m[3])
    )


class PyBulletPlant:
    """Implements `sitl_bridge.plant.Plant` over a PyBullet multibody rover."""

    def __init__(
        self,
        vehicle: VehicleParams,
        sim: SimParams,
        terrain: Terrain | None = None,
        heightfield_file: str | Path | None = None,
        control_rate_hz: float = 50.0,
        start_t_s: float = 0.0,
        contact_law: ContactLaw | None = None,
    ) -> None:
        self.steps_per_tick = steps_per_tick(sim.physics.rate_hz, control_rate_hz)
        self._vehicle = vehicle
        self._sim = sim
        self.terrain = terrain or make_terrain(sim.terrain, sim.physics.seed, heightfield_file)
        self._law = contact_law or make_contact_law(sim.contact)
        self.world: World = build_world(vehicle, sim, self.terrain)
        self._client = self.world.client
        self._body = self.world.rover
        self._t_s = start_t_s
        self._dt_s = 1.0 / sim.physics.rate_hz

        inertias = link_inertias(vehicle)
        lower = inertias["lower"]
        upper = inertias["upper"]
        self._com_local: Vec3 = inertias["chassis"].com_m
        self._wheel_from_com: Vec3 = (0.0, 0.0, -vehicle.leg.lower_length_m - lower.com_m[2])
        self._radius_m = vehicle.wheel.radius_m
        self._spin_inertia = vehicle.wheel.inertia_kgm2
        implicit = sim.physics.implicit_motor_slope
        self._wheel_slope = motor_slope_nms_per_rad(vehicle.wheel_motor) if implicit else 0.0
        self._leg_slope = motor_slope_nms_per_rad(vehicle.leg_motor) if implicit else 0.0
        self._leg_limit_nm = motor_current_limit_torque_nm(vehicle.leg_motor)
        # Mass a tyre force moves in one step: the lower link with its wheel along the heading
        # (it swings on the knee), the chassis' roll mode shared by four wheels across it.
        self._limit = sim.physics.explicit_damping_limit
        self._mobile_mass_t_kg = lower.mass_kg
        depth_m = (
            -vehicle.chassis.com_z_m
            + vehicle.leg.upper_length_m * math.cos(vehicle.leg.alpha_nominal_rad)
            + vehicle.leg.lower_length_m
            * math.cos(vehicle.leg.alpha_nominal_rad - vehicle.leg.beta_nominal_rad)
            + vehicle.wheel.radius_m
        )
        self._mobile_mass_l_kg = 0.25 * vehicle.chassis.inertia_xx_kgm2 / depth_m**2
        # Self inertias about the joints (links straight; good to the order the caps need).
        self._knee_inertia = lower.inertia_kgm2[1] + lower.mass_kg * lower.com_m[2] ** 2
        la = vehicle.leg.upper_length_m
        self._hip_inertia = (
            upper.inertia_kgm2[1]
            + upper.mass_kg * upper.com_m[2] ** 2
            + self._knee_inertia
            + lower.mass_kg * la * la
        )

        self._wheels = tuple(Wheel)
        self._hips = [self.world.hip_joint[w] for w in self._wheels]
        self._knees = [self.world.knee_joint[w] for w in self._wheels]
        self._joints = self._hips + self._knees
        self._link_row = {link: i for i, link in enumerate(self._knees)}
        self._spin_rate = [0.0] * 4
        self._spin_angle = [0.0] * 4
        # Shear caps in proportion to the load up to 1.25 static shares (contact.shear_slope_cap).
        self._cap_load_n = 1.25 * 0.25 * vehicle.total_mass_kg * STANDARD_GRAVITY_MPS2
        self._truth: PlantTruth | None = None
        self._read_state()
        self._ref_vel_prev = self._ref_vel_enu
        self._accel_enu: Vec3 = (0.0, 0.0, 0.0)

    # --- the Plant contract ---------------------------------------------------------------

    def step(
        self,
        dt_s: float,
        wheel_torque_nm: Mapping[Wheel, float],
        leg_torque_nm: Mapping[Wheel, float],
    ) -> None:
        if dt_s != self._dt_s:
            if not dt_s > 0.0:
                raise ValueError(f"physics step must be positive, got {dt_s} s")
            self._dt_s = dt_s
            p.setTimeStep(dt_s, physicsClientId=self._client)
        dt = self._dt_s
        client = self._client
        self._control_legs(dt, leg_torque_nm)
        self._apply_tyres(dt, wheel_torque_nm)
        p.stepSimulation(physicsClientId=client)
        self._t_s += dt
        for i in range(4):
            self._spin_angle[i] += self._spin_rate[i] * dt
        self._ref_vel_prev = self._ref_vel_enu
        self._read_state()
        v0, v1 = self._ref_vel_prev, self._ref_vel_enu
        self._accel_enu = ((v1[0] - v0[0]) / dt, (v1[1] - v0[1]) / dt, (v1[2] - v0[2]) / dt)
        self._truth = None

    def truth(self) -> PlantTruth:
        if self._truth is None:
            self._truth = self._make_truth()
        return self._truth

    # --- more than the contract, for the bridge and the tests -----------------------------

    def shaft_rates_radps(self) -> tuple[list[float], list[float]]:
        """Wheel spin and hip rates now, in `Wheel` order: what `truth()` reports, without
        building it (the motor model reads them every physics step; truth is read per tick)."""
        return list(self._spin_rate), [js[1] for js in self._joint_states[:4]]

    @property
    def dt_s(self) -> float:
        return self._dt_s

    @property
    def t_s(self) -> float:
        return self._t_s

    def contacts(self) -> dict[Wheel, WheelContactState]:
        """Each wheel's contact after the last step (simulator frame)."""
        return dict(zip(self._wheels, self._contact, strict=True))

    def close(self) -> None:
        if self._client >= 0:
            p.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self) -> PyBulletPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- per step ----------------------------------------------------------------------

    def _control_legs(self, dt: float, leg_torque_nm: Mapping[Wheel, float]) -> None:
        client, body = self._client, self._body
        states = self._joint_states
        knee_tau = []
        end = self._vehicle.end_stop
        spring = self._vehicle.spring
        cap = self._sim.physics.explicit_damping_limit * self._knee_inertia / dt
        stop_damping = min(end.damping_nms_per_rad, cap)
        spring_damping = min(spring.damping_nms_per_rad, cap)
        for i in range(4):
            beta, beta_rate = states[4 + i][0], states[4 + i][1]
            tau = -spring.stiffness_nm_per_rad * (beta - spring.rest_angle_rad)
            tau -= spring_damping * beta_rate
            # End stops push only: a damped penalty that never pulls the link back.
            if beta < end.beta_min_rad:
                push = end.stiffness_nm_per_rad * (end.beta_min_rad - beta)
                tau += max(0.0, push - stop_damping * beta_rate)
            elif beta > end.beta_max_rad:
                push = end.stiffness_nm_per_rad * (beta - end.beta_max_rad)
                tau -= max(0.0, push + stop_damping * beta_rate)
            knee_tau.append(tau)
        hip_tau = [float(leg_torque_nm.get(w, 0.0)) for w in self._wheels]
        if self._leg_slope > 0.0:
            b, limit = self._leg_slope, self._leg_limit_nm
            gain = b * dt / (self._hip_inertia + b * dt)
            targets = []
            for i in range(4):
                tau, rate = hip_tau[i], states[i][1]
                if abs(tau) >= limit * (1.0 - 1e-9):
                    targets.append(rate + math.copysign(_FAR_TARGET * limit / b, tau))
                else:
                    targets.append(rate + tau / b)
            p.setJointMotorControlArray(
                body,
                self._hips,
                p.VELOCITY_CONTROL,
                targetVelocities=targets,
                forces=[limit] * 4,
                velocityGains=[gain] * 4,
                physicsClientId=client,
            )
            p.setJointMotorControlArray(
                body, self._knees, p.TORQUE_CONTROL, forces=knee_tau, physicsClientId=client
            )
        else:
            p.setJointMotorControlArray(
                body, self._joints, p.TORQUE_CONTROL, forces=hip_tau + knee_tau,
                physicsClientId=client,
            )  # fmt: skip

    def _apply_tyres(self, dt: float, wheel_torque_nm: Mapping[Wheel, float]) -> None:
        client, body = self._client, self._body
        law = self._law
        r = self._radius_m
        # Explicit on the leg's side, the slopes of the two forces along t (shear against
        # s_t, compaction resistance against the travel speed) are capped at half of
        # limit·m/dt each, so that together they stay within the explicit bound.
        cap_t = 0.5 * self._limit * self._mobile_mass_t_kg / dt
        cap_r = cap_t
        cap_l = self._limit * self._mobile_mass_l_kg / dt
        inertia, slope = self._spin_inertia, self._wheel_slope
        spin_rate, links, contacts = self._spin_rate, self._knees, self._contact
        world = p.WORLD_FRAME
        for i, w in enumerate(self._wheels):
            c = contacts[i]
            tau_cmd = float(wheel_torque_nm.get(w, 0.0))
            ax = c.axle_enu
            if c.normal_load_n <= 0.0:
                spun = spin_step(dt, inertia, r, tau_cmd, slope, 0.0, 0.0)
                spin_rate[i] += spun.delta_rate_radps
                m = spun.motor_torque_nm
                torque = (-m * ax[0], -m * ax[1], -m * ax[2])
                p.applyExternalTorque(body, links[i], torque, world, physicsClientId=client)
                continue
            s_t, s_l = c.slip_longitudinal_mps, c.slip_lateral_mps
            f = law.forces(c.normal_load_n, s_t, s_l, c.travel_speed_mps)
            # Below its cap a force turns viscous (|F| <= cap·|v|), the shear's cap by the load.
            cap_s = shear_slope_cap(cap_t, c.normal_load_n, self._cap_load_n)
            shear = capped_force(f.shear_n, cap_s, s_t)
            shear_slope = min(f.shear_slope_n_per_mps, cap_s)
            resistance = capped_force(f.resistance_n, cap_r, c.travel_speed_mps)
            lateral = capped_force(f.lateral_n, cap_l, s_l)
            spun = spin_step(dt, inertia, r, tau_cmd, slope, shear, shear_slope)
            spin_rate[i] += spun.delta_rate_radps
            along = spun.shear_n + resistance
            t, lat, pt, ce = c.t_enu, c.l_enu, c.point_enu, c.centre_enu
            fx, fy, fz = along * t[0], along * t[1], along * t[2]
            force = (fx + lateral * lat[0], fy + lateral * lat[1], fz + lateral * lat[2])
            # The longitudinal forces act through the axle (the wheel is free to spin): applied
            # at the contact point, their moment about the centre, arm × F, is taken back out.
            rx, ry, rz = pt[0] - ce[0], pt[1] - ce[1], pt[2] - ce[2]
            m = spun.motor_torque_nm
            torque = (
                -m * ax[0] - (ry * fz - rz * fy),
                -m * ax[1] - (rz * fx - rx * fz),
                -m * ax[2] - (rx * fy - ry * fx),
            )
            p.applyExternalForce(body, links[i], force, pt, world, physicsClientId=client)
            p.applyExternalTorque(body, links[i], torque, world, physicsClientId=client)

    def _read_state(self) -> None:
        client, body = self._client, self._body
        self._joint_states = p.getJointStates(body, self._joints, physicsClientId=client)
        links = p.getLinkStates(body, self._knees, computeLinkVelocity=1, physicsClientId=client)
        points = p.getContactPoints(body, self.world.ground, physicsClientId=client)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
        vel, omega = p.getBaseVelocity(body, physicsClientId=client)
        self._base: tuple[Any, ...] = (pos, orn, vel, omega)
        m = p.getMatrixFromQuaternion(orn)
        cl = self._com_local
        arm = (
            -(m[0] * cl[0] + m[1] * cl[1] + m[2] * cl[2]),
            -(m[3] * cl[0] + m[4] * cl[1] + m[5] * cl[2]),
            -(m[6] * cl[0] + m[7] * cl[1] + m[8] * cl[2]),
        )
        wx = _cross(omega, arm)
        self._ref_pos_enu: Vec3 = (pos[0] + arm[0], pos[1] + arm[1], pos[2] + arm[2])
        self._ref_vel_enu: Vec3 = (vel[0] + wx[0], vel[1] + wx[1], vel[2] + wx[2])

        self._contact = wheel_contacts(
            points, links, self._link_row, self._spin_rate, self._radius_m, self._wheel_from_com[2]
        )

    # --- truth -------------------------------------------------------------------------

    def _make_truth(self) -> PlantTruth:
        _, orn, _, omega = self._base
        m = p.getMatrixFromQuaternion(orn)  # R_enu_flu, row-major
        # R_ned_frd = T R_enu_flu F (sitl_bridge.physics.enu), written out:
        # [[m3, -m4, -m5], [m0, -m1, -m2], [-m6, m7, m8]].
        attitude = _euler_from_enu_flu(m)
        # Body rates and specific force: v_frd = F R_enu_fluᵀ v_enu.
        a = self._accel_enu
        f_enu = (a[0], a[1], a[2] + STANDARD_GRAVITY_MPS2)

        def to_frd(v: Any) -> Vec3:
            x = m[0] * v[0] + m[3] * v[1] + m[6] * v[2]
            y = m[1] * v[0] + m[4] * v[1] + m[7] * v[2]
            z = m[2] * v[0] + m[5] * v[1] + m[8] * v[2]
            return (x, -y, -z)

        pos, vel = self._ref_pos_enu, self._ref_vel_enu
        wheels = {}
        legs = {}
        js = self._joint_states
        for i, w in enumerate(self._wheels):
            c = self._contact[i]
            wheels[w] = _frozen(
                WheelTruth,
                spin_angle_rad=self._spin_angle[i],
                spin_rate_radps=self._spin_rate[i],
                normal_load_n=c.normal_load_n,
                slip_longitudinal_mps=c.slip_longitudinal_mps,
                slip_lateral_mps=-c.slip_lateral_mps if c.normal_load_n > 0.0 else 0.0,
            )
            legs[w] = _frozen(
                LegTruth,
                alpha_rad=js[i][0],
                alpha_rate_radps=js[i][1],
                beta_rad=js[4 + i][0],
                beta_rate_radps=js[4 + i][1],
            )
        return _frozen(
            PlantTruth,
            t_s=self._t_s,
            pos_ned_m=(pos[1], pos[0], -pos[2]),
            vel_ned_mps=(vel[1], vel[0], -vel[2]),
            attitude=attitude,
            omega_frd_radps=to_frd(omega),
            specific_force_frd_mps2=to_frd(f_enu),
            wheels=wheels,
            legs=legs,
        )
