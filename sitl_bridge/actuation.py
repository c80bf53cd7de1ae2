"""Between the emulated motor controllers and the plant, for each physics step and each tick.

Each physics step: every motor's duty (RoboClaw, or the autopilot's side throttle on the
wheels) becomes armature voltage (duty × pack voltage), the DC motor model gives its torque at
its shaft's speed (`sitl_bridge.plants.drivetrain`), the pack supplies the electrical power
plus the idle load (`sitl_bridge.power`, `sitl_bridge.battery`). Each tick: the encoder counts
and speeds, the motor currents, the knee angles and the pack voltage go back to the emulated
controllers (sitl_bridge/README.md, "Serial ports").

The duties are read once per tick: nothing can change them between the tick's physics steps
(the controllers are served between ticks), so the hot loop builds nothing it does not need.
"""

from __future__ import annotations

from collections.abc import Mapping

from companion.geometry import Wheel
from companion.params.vehicle import VehicleParams
from companion.params.wiring import (
    Actuator,
    ActuatorKind,
    WiringParams,
    counts_per_rad,
    encoder_counts,
)
from sitl_bridge.battery import Battery
from sitl_bridge.plant import Plant
from sitl_bridge.plants.drivetrain import motor_outputs
from sitl_bridge.power import PowerLedger, pack_current_a, record
from sitl_bridge.roboclaw import RoboClawBus

__all__ = ["Actuation"]

_WHEELS = tuple(Wheel)


class Actuation:
    """The drivetrain's bookkeeping: torques from duties, the pack's load, the feedback."""

    def __init__(self, vehicle: VehicleParams, wiring: WiringParams, idle_load_w: float) -> None:
        self._vehicle = vehicle
        self._wiring = wiring
        self._idle_w = idle_load_w
        self._wheel = {w: Actuator.wheel_motor(w) for w in _WHEELS}
        self._leg = {w: Actuator.leg_motor(w) for w in _WHEELS}
        self._keys = {a: a.key for a in (*self._wheel.values(), *self._leg.values())}
        self._wheel_cpr = counts_per_rad(vehicle, ActuatorKind.WHEEL)
        self._leg_cpr = counts_per_rad(vehicle, ActuatorKind.LEG)
        self._power = PowerLedger()  # energy per motor, for battery sizing (thesis §10)
        # The steps' powers not yet in the ledger: nothing in a tick reads the ledger, so the
        # bridge folds them in (`settle`) once the companion has its tick's telemetry.
        self._unrecorded: list[tuple[dict[str, float], float]] = []
        self.currents: dict[Actuator, float] = dict.fromkeys(self._keys, 0.0)

    def leg_duties(self, bus: RoboClawBus) -> dict[Wheel, float]:
        return {w: bus.duty(self._leg[w]) for w in _WHEELS}

    def step(
        self,
        plant: Plant,
        battery: Battery,
        wheel_duty: Mapping[Wheel, float],
        leg_duty: Mapping[Wheel, float],
        dt_s: float,
    ) -> None:
        """One physics step of `dt_s` at these duties."""
        truth = plant.truth()
        volts = battery.voltage_v
        spin = {w: truth.wheels[w].spin_rate_radps for w in _WHEELS}
        hip = {w: truth.legs[w].alpha_rate_radps for w in _WHEELS}
        wheels = motor_outputs(self._vehicle.wheel_motor, wheel_duty, spin, volts)
        legs = motor_outputs(self._vehicle.leg_motor, leg_duty, hip, volts)
        power_w: dict[str, float] = {}
        for w in _WHEELS:
            wheel, leg = self._wheel[w], self._leg[w]
            power_w[self._keys[wheel]] = wheels[w].electrical_power_w
            power_w[self._keys[leg]] = legs[w].electrical_power_w
            self.currents[wheel] = wheels[w].current_a
            self.currents[leg] = legs[w].current_a
        battery.draw(pack_current_a(power_w, self._idle_w, volts), dt_s)
        self._unrecorded.append((power_w, dt_s))
        plant.step(
            dt_s,
            {w: o.torque_nm for w, o in wheels.items()},
            {w: o.torque_nm for w, o in legs.items()},
        )

    @property
    def power(self) -> PowerLedger:
        """Energy per motor up to the last step."""
        self.settle()
        return self._power

    def settle(self) -> None:
        """Fold the steps' powers into the ledger, in order (the same sums as step by step)."""
        ledger, idle_w = self._power, self._idle_w
        for power_w, dt_s in self._unrecorded:
            ledger = record(ledger, power_w, idle_w, dt_s)
        self._power = ledger
        self._unrecorded.clear()

    def feed_back(self, plant: Plant, bus: RoboClawBus, battery_v: float) -> None:
        """Encoders, speeds, currents, knee angles and pack voltage to the controllers."""
        t = plant.truth()
        for w in _WHEELS:
            wt, lt = t.wheels[w], t.legs[w]
            wheel, leg = self._wheel[w], self._leg[w]
            bus.set_feedback(
                wheel,
                round(wt.spin_angle_rad * self._wheel_cpr),
                round(wt.spin_rate_radps * self._wheel_cpr),
                self.currents[wheel],
            )
            bus.set_feedback(
                leg,
                # The hips read 0 at their homing stop (wiring alpha_at_zero_deg), as on the rover.
                encoder_counts(self._wiring.actuators[leg], lt.alpha_rad, self._leg_cpr),
                round(lt.alpha_rate_radps * self._leg_cpr),
                self.currents[leg],
            )
        bus.set_knee_angles({w: t.legs[w].beta_rad for w in _WHEELS})
        bus.set_battery_v(battery_v)
