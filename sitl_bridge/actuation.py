"""Between the emulated motor controllers and the plant, for each physics step and each tick.

Each physics step: every motor's duty (RoboClaw, or the autopilot's side throttle on the
wheels) becomes armature voltage (duty × pack voltage), the DC motor model gives its torque at
its shaft's speed (`sitl_bridge.motor`), the pack supplies the electrical power
plus the idle load (`sitl_bridge.power`, `sitl_bridge.battery`). Each tick: the encoder counts
and speeds, the motor currents, the knee angles and the pack voltage go back to the emulated
controllers (sitl_bridge/README.md, "Serial ports").

The duties are read once per tick: nothing can change them between the tick's physics steps
(the controllers are served between ticks), so the hot loop builds nothing it does not need.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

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
from sitl_bridge.motor import motor_output
from sitl_bridge.plant import Plant
from sitl_bridge.power import EnergyMeter, PowerLedger, pack_current_a
from sitl_bridge.roboclaw import RoboClawBus

__all__ = ["Actuation"]

_WHEELS = tuple(Wheel)


def _shaft_rates(plant: Plant) -> tuple[Sequence[float], Sequence[float]]:
    """Wheel spin and hip rates in `Wheel` order: from the plant directly when it can give
    them without building its truth (the PyBullet plant), else from `truth()`."""
    direct = getattr(plant, "shaft_rates_radps", None)
    if direct is not None:
        rates: tuple[Sequence[float], Sequence[float]] = direct()
        return rates
    t = plant.truth()
    return [t.wheels[w].spin_rate_radps for w in _WHEELS], [
        t.legs[w].alpha_rate_radps for w in _WHEELS
    ]


class Actuation:
    """The drivetrain's bookkeeping: torques from duties, the pack's load, the feedback."""

    def __init__(self, vehicle: VehicleParams, wiring: WiringParams, idle_load_w: float) -> None:
        self._vehicle = vehicle
        self._wiring = wiring
        self._idle_w = idle_load_w
        self._wheel = {w: Actuator.wheel_motor(w) for w in _WHEELS}
        self._leg = {w: Actuator.leg_motor(w) for w in _WHEELS}
        self._wheel_cpr = counts_per_rad(vehicle, ActuatorKind.WHEEL)
        self._leg_cpr = counts_per_rad(vehicle, ActuatorKind.LEG)
        self._energy = EnergyMeter()  # energy per motor, for battery sizing (thesis §10)
        self._corners = tuple((w, self._wheel[w].key, self._leg[w].key) for w in _WHEELS)
        # Each motor's armature current over the last step, by key.
        self._currents = {a.key: 0.0 for a in (*self._wheel.values(), *self._leg.values())}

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
        spin, hip = _shaft_rates(plant)
        volts = battery.voltage_v
        wheel_motor, leg_motor = self._vehicle.wheel_motor, self._vehicle.leg_motor
        power_w: dict[str, float] = {}  # wheel_1, leg_1, wheel_2, ...: the order summed
        wheel_torque: dict[Wheel, float] = {}
        leg_torque: dict[Wheel, float] = {}
        currents = self._currents
        for i, (w, wheel_key, leg_key) in enumerate(self._corners):
            # As `plants.drivetrain.motor_outputs`: duty clamped to ±1, times the pack voltage.
            duty = max(-1.0, min(1.0, wheel_duty.get(w, 0.0)))
            wheel = motor_output(wheel_motor, duty * volts, spin[i])
            duty = max(-1.0, min(1.0, leg_duty.get(w, 0.0)))
            leg = motor_output(leg_motor, duty * volts, hip[i])
            power_w[wheel_key] = wheel.electrical_power_w
            power_w[leg_key] = leg.electrical_power_w
            currents[wheel_key] = wheel.current_a
            currents[leg_key] = leg.current_a
            wheel_torque[w] = wheel.torque_nm
            leg_torque[w] = leg.torque_nm
        battery.draw(pack_current_a(power_w, self._idle_w, volts), dt_s)
        self._energy.add(power_w, self._idle_w, dt_s)
        plant.step(dt_s, wheel_torque, leg_torque)

    @property
    def power(self) -> PowerLedger:
        """Energy per motor up to the last step."""
        return self._energy.ledger()

    def feed_back(self, plant: Plant, bus: RoboClawBus, battery_v: float) -> None:
        """Encoders, speeds, currents, knee angles and pack voltage to the controllers."""
        t = plant.truth()
        for w, wheel_key, leg_key in self._corners:
            wt, lt = t.wheels[w], t.legs[w]
            leg = self._leg[w]
            bus.set_feedback(
                self._wheel[w],
                round(wt.spin_angle_rad * self._wheel_cpr),
                round(wt.spin_rate_radps * self._wheel_cpr),
                self._currents[wheel_key],
            )
            bus.set_feedback(
                leg,
                # The hips read 0 at their homing stop (wiring alpha_at_zero_deg), as on the rover.
                encoder_counts(self._wiring.actuators[leg], lt.alpha_rad, self._leg_cpr),
                round(lt.alpha_rate_radps * self._leg_cpr),
                self._currents[leg_key],
            )
        bus.set_knee_angles({w: t.legs[w].beta_rad for w in _WHEELS})
        bus.set_battery_v(battery_v)
