"""Motion controller: commanded (v, ω) to RC PWM, then to side torques (SPEC §6).

Two PIDs, forward speed and yaw rate, each with a gain set per manoeuvre (gain scheduling) and
a bumpless transfer when the manoeuvre changes. Their outputs are the throttle and steering
PWM deviations from neutral; the mixer (`companion.control.skid`) turns them into side torque
demands. Before the loops the command is made feasible: speed and yaw rate clamped, the pair
trimmed so neither side must exceed the wheel speed limit (the turn is kept, as in the mixer),
and the commanded ICR held inside the wheelbase (Caracciolo et al., `companion.model.kinematics`).

Pure: `step(state, inputs, params, geometry, dt_s) -> (state, output)`; `MotionController`
wraps it for the loop and checks the parameters against the vehicle once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from companion.control.motor_map import max_output_torque_nm
from companion.control.params import ControlParams, LimitParams, SpeedGains, YawRateGains
from companion.control.pid import PidConfig, PidOutput, PidState, pid_step, transfer
from companion.control.skid import SideTorques, fraction_to_pwm, headroom, mix, side_torques
from companion.geometry import WheelGeometry, nominal_geometry
from companion.guidance.manoeuvre import Manoeuvre
from companion.model.kinematics import (
    BodyVelocity,
    enforce_icr_bound,
    icr_x_m,
    limit_to_wheel_speed,
)
from companion.params.schema import ParamError
from companion.params.vehicle import VehicleParams

__all__ = [
    "MotionController",
    "MotionInputs",
    "MotionOutput",
    "MotionState",
    "speed_pid_config",
    "step",
    "yaw_rate_pid_config",
]


@dataclass(frozen=True)
class MotionInputs:
    speed_cmd_mps: float  # forward, body x
    yaw_rate_cmd_radps: float  # FRD, clockwise-positive
    speed_mps: float  # measured forward speed (body x)
    yaw_rate_radps: float  # measured yaw rate
    manoeuvre: Manoeuvre


@dataclass(frozen=True)
class MotionState:
    speed: PidState = field(default_factory=PidState)
    yaw_rate: PidState = field(default_factory=PidState)
    manoeuvre: Manoeuvre | None = None
    speed_ramp_mps: float | None = None  # the ramped speed setpoint (None: start from measured)


@dataclass(frozen=True)
class MotionOutput:
    throttle_pwm_us: float
    steering_pwm_us: float
    torques: SideTorques
    speed_cmd_mps: float  # the command after the limits
    yaw_rate_cmd_radps: float
    icr_x_cmd_m: float | None  # commanded x_ICR (None when not turning)
    speed_pid: PidOutput
    yaw_rate_pid: PidOutput
    throttle_limited: bool  # the mixer cut throttle to keep steering (or the reverse)
    steering_limited: bool
    released: bool  # at rest in STOP: outputs neutral, loops reset


def _speed_gains(params: ControlParams, manoeuvre: Manoeuvre) -> SpeedGains:
    loop = params.speed
    return {
        Manoeuvre.ROTATE: loop.rotate,
        Manoeuvre.MOVE: loop.move,
        Manoeuvre.APPROACH: loop.approach,
        Manoeuvre.STOP: loop.stop,
    }[manoeuvre]


def _yaw_rate_gains(params: ControlParams, manoeuvre: Manoeuvre) -> YawRateGains:
    loop = params.yaw_rate
    return {
        Manoeuvre.ROTATE: loop.rotate,
        Manoeuvre.MOVE: loop.move,
        Manoeuvre.APPROACH: loop.approach,
        Manoeuvre.STOP: loop.stop,
    }[manoeuvre]


def speed_pid_config(params: ControlParams, manoeuvre: Manoeuvre) -> PidConfig:
    """The speed loop's PID for a manoeuvre: its gain set, outputs in µs about neutral."""
    g = _speed_gains(params, manoeuvre)
    half = params.mixer.half_range_pwm_us
    return PidConfig(
        kp=g.kp_us_per_mps,
        ki=g.ki_us_per_m,
        kd=g.kd_us_s2_per_m,
        ff=g.ff_us_per_mps,
        ff_static=g.ff_static_us,
        ff_static_band=params.speed.ff_static_band_mps,
        output_min=-half,
        output_max=half,
        integrator_limit=params.speed.integrator_limit_us,
        d_cutoff_hz=params.speed.d_cutoff_hz,
        slew_per_s=params.speed.slew_us_per_s,
    )


def yaw_rate_pid_config(params: ControlParams, manoeuvre: Manoeuvre) -> PidConfig:
    """The yaw-rate loop's PID for a manoeuvre: its gain set, outputs in µs about neutral."""
    g = _yaw_rate_gains(params, manoeuvre)
    half = params.mixer.half_range_pwm_us
    return PidConfig(
        kp=g.kp_us_per_radps,
        ki=g.ki_us_per_rad,
        kd=g.kd_us_s2_per_rad,
        ff=g.ff_us_per_radps,
        ff_static=g.ff_static_us,
        ff_static_band=params.yaw_rate.ff_static_band_radps,
        output_min=-half,
        output_max=half,
        integrator_limit=params.yaw_rate.integrator_limit_us,
        d_cutoff_hz=params.yaw_rate.d_cutoff_hz,
        slew_per_s=params.yaw_rate.slew_us_per_s,
    )


class _PidConfigCache:
    """The two loops' PIDs per manoeuvre for the parameter instance last seen: the same
    configs every tick until a GCS edit replaces the instance (frozen: it never changes in
    place). The instance and its configs are one entry, read once per call, so a caller
    always gets the configs of the instance it passed."""

    def __init__(self) -> None:
        self._entry: tuple[object, dict[Manoeuvre, tuple[PidConfig, PidConfig]]] = (None, {})

    def get(self, params: ControlParams, manoeuvre: Manoeuvre) -> tuple[PidConfig, PidConfig]:
        entry = self._entry
        if entry[0] is not params:
            entry = (params, {})
            self._entry = entry
        configs = entry[1].get(manoeuvre)
        if configs is None:
            configs = (speed_pid_config(params, manoeuvre), yaw_rate_pid_config(params, manoeuvre))
            entry[1][manoeuvre] = configs
        return configs


_PID_CONFIGS = _PidConfigCache()


def _ramp(
    last_mps: float | None, target_mps: float, measured_mps: float, lim: LimitParams, dt_s: float
) -> tuple[float, bool]:
    """The speed setpoint moved towards the command at most at the accel/decel limit (no ramp
    when that limit is 0), and while speeding up never more than `speed_lead_mps` ahead of the
    measured speed. Returns the setpoint and whether a limit holds it short of the command."""
    if last_mps is None:
        # A fresh ramp starts where the rover is, so taking over a rolling rover is bumpless.
        last_mps = max(-lim.max_speed_mps, min(lim.max_speed_mps, measured_mps))
    if target_mps * last_mps < 0.0 and lim.decel_mps2 <= 0.0:
        # A reversal without a decel limit: the stop is immediate, the rest is speeding up.
        last_mps = 0.0
    speeding_up = abs(target_mps) > abs(last_mps) and target_mps * last_mps >= 0.0
    rate = lim.accel_mps2 if speeding_up else lim.decel_mps2
    if rate <= 0.0:
        return target_mps, False
    step_max = rate * dt_s
    value = max(last_mps - step_max, min(last_mps + step_max, target_mps))
    if speeding_up:
        # Lead bound about the measured speed in the direction of travel (a rover rolling
        # the other way counts as at rest: the bound never pulls the setpoint across zero).
        sign = 1.0 if target_mps >= 0.0 else -1.0
        ahead = max(0.0, sign * measured_mps) + lim.speed_lead_mps
        value = sign * min(sign * value, ahead)
    return value, value != target_mps


def _narrowed(config: PidConfig, share: float) -> PidConfig:
    return replace(
        config, output_min=config.output_min * share, output_max=config.output_max * share
    )


def _loops(
    speed_state: PidState,
    yaw_state: PidState,
    v_cmd: float,
    w_cmd: float,
    inputs: MotionInputs,
    speed_cfg: PidConfig,
    yaw_cfg: PidConfig,
    params: ControlParams,
    dt_s: float,
    ramp_held: bool,
) -> tuple[PidState, PidOutput, PidState, PidOutput, tuple[bool, bool]]:
    """Both PIDs, the mixer's winner first: the loser's output is limited to what the mixer
    leaves it (`skid.headroom`), so its integrator cannot wind up while its share is taken
    (the speed integrator during a pivot's full steering would otherwise overshoot the cruise
    speed once the turn lets go). Returns whether each loop was held by that headroom.

    Conditional integration: while the ramp holds the speed setpoint short of the command and
    the rover is still speeding up towards it, the speed error is the lag of a plant that is
    accelerating, not a steady deficit of thrust, and the speed integrator is held (it may
    unwind, not grow). Once the rover stops gaining speed (a slope, soft sand) it integrates
    again, so a real deficit is still found. Without this the turn-in after a pivot wound it
    up by 30 us and the rover overshot the cruise speed by 0.14 m/s."""
    half = params.mixer.half_range_pwm_us
    priority = params.mixer.steering_priority
    hold = ramp_held and speed_state.slope * v_cmd > 0.0
    if priority >= 0.5:
        yaw_state, yaw_out = pid_step(yaw_state, w_cmd, inputs.yaw_rate_radps, yaw_cfg, dt_s)
        share, _ = headroom(yaw_out.output / half, 0.0, priority)
        speed_state, speed_out = pid_step(
            speed_state, v_cmd, inputs.speed_mps, _narrowed(speed_cfg, share), dt_s, hold
        )
        return (
            speed_state,
            speed_out,
            yaw_state,
            yaw_out,
            (share < 1.0 and speed_out.saturated, False),
        )
    speed_state, speed_out = pid_step(speed_state, v_cmd, inputs.speed_mps, speed_cfg, dt_s, hold)
    _, share = headroom(0.0, speed_out.output / half, priority)
    yaw_state, yaw_out = pid_step(
        yaw_state, w_cmd, inputs.yaw_rate_radps, _narrowed(yaw_cfg, share), dt_s
    )
    return speed_state, speed_out, yaw_state, yaw_out, (False, share < 1.0 and yaw_out.saturated)


def step(
    state: MotionState,
    inputs: MotionInputs,
    params: ControlParams,
    geometry: WheelGeometry,
    dt_s: float,
) -> tuple[MotionState, MotionOutput]:
    for name in ("speed_cmd_mps", "yaw_rate_cmd_radps", "speed_mps", "yaw_rate_radps"):
        if not math.isfinite(getattr(inputs, name)):
            raise ValueError(f"motion step: {name} = {getattr(inputs, name)} is not finite")
    lim = params.limits
    v_cmd = max(-lim.max_speed_mps, min(lim.max_speed_mps, inputs.speed_cmd_mps))
    ramp, ramp_held = _ramp(state.speed_ramp_mps, v_cmd, inputs.speed_mps, lim, dt_s)
    v_cmd = ramp
    w_cmd = max(-lim.max_yaw_rate_radps, min(lim.max_yaw_rate_radps, inputs.yaw_rate_cmd_radps))
    v_cmd, w_cmd = limit_to_wheel_speed(v_cmd, w_cmd, geometry.half_track_m, lim.max_side_speed_mps)
    commanded = enforce_icr_bound(
        BodyVelocity(v_cmd, -lim.icr_x_m * w_cmd, w_cmd),
        geometry.rear_axle_m,
        geometry.front_axle_m,
        lim.icr_margin_m,
    )

    speed_cfg, yaw_cfg = _PID_CONFIGS.get(params, inputs.manoeuvre)
    speed_state, yaw_state = state.speed, state.yaw_rate
    if state.manoeuvre is not None and inputs.manoeuvre is not state.manoeuvre:
        # Gain scheduling without a bump: the new gains continue from the last output.
        speed_state = transfer(speed_state, speed_cfg)
        yaw_state = transfer(yaw_state, yaw_cfg)
        if state.manoeuvre is Manoeuvre.ROTATE:
            # The pivot's speed integral held the rover on the spot against the drift its
            # turning resistance gives a pivot (~20 us); that ends with the pivot, and carried
            # into the drive it overshot the cruise speed (0.56 m/s for 0.5). The setpoint and
            # its feed-forward step up at this same tick, so the output bump is absorbed.
            speed_state = replace(speed_state, integrator=0.0)
    released = (
        inputs.manoeuvre is Manoeuvre.STOP
        and abs(inputs.speed_mps) < lim.stopped_speed_mps
        and abs(inputs.yaw_rate_radps) * geometry.half_track_m < lim.stopped_speed_mps
    )
    ramp_state: float | None = ramp
    if released:
        # At rest in STOP: let go (friction holds a skid-steer) and forget the integrators, as
        # ArduPilot's stop throttle does; otherwise a held integral would creep the rover on.
        speed_state, yaw_state = PidState(), PidState()
        ramp_state = None
        speed_out = yaw_out = PidOutput(0.0, 0.0, 0.0, 0.0, 0.0, False)
        held = (False, False)
    else:
        speed_state, speed_out, yaw_state, yaw_out, held = _loops(
            speed_state,
            yaw_state,
            v_cmd,
            w_cmd,
            inputs,
            speed_cfg,
            yaw_cfg,
            params,
            dt_s,
            ramp_held,
        )

    mixer = params.mixer
    result = mix(
        speed_out.output / mixer.half_range_pwm_us,
        yaw_out.output / mixer.half_range_pwm_us,
        mixer.steering_priority,
    )
    out = MotionOutput(
        throttle_pwm_us=fraction_to_pwm(speed_out.output / mixer.half_range_pwm_us, mixer),
        steering_pwm_us=fraction_to_pwm(yaw_out.output / mixer.half_range_pwm_us, mixer),
        torques=side_torques(result, mixer),
        speed_cmd_mps=commanded.v_x_mps,
        yaw_rate_cmd_radps=commanded.yaw_rate_radps,
        icr_x_cmd_m=icr_x_m(commanded),
        speed_pid=speed_out,
        yaw_rate_pid=yaw_out,
        throttle_limited=result.throttle_limited or held[0],
        steering_limited=result.steering_limited or held[1],
        released=released,
    )
    return MotionState(speed_state, yaw_state, inputs.manoeuvre, ramp_state), out


class MotionController:
    """Stateful wrapper over `step`, checked against the vehicle's motors at construction."""

    def __init__(
        self, params: ControlParams, vehicle: VehicleParams, geometry: WheelGeometry | None = None
    ) -> None:
        capable = max_output_torque_nm(vehicle.wheel_motor)
        if params.mixer.full_scale_wheel_torque_nm > capable:
            raise ParamError(
                f"mixer.full_scale_wheel_torque_nm = {params.mixer.full_scale_wheel_torque_nm} "
                f"N m exceeds what the wheel motors give at their current limit ({capable:.1f} N m)"
            )
        self.params = params
        self.geometry = geometry if geometry is not None else nominal_geometry(vehicle)
        self.state = MotionState()

    def update(self, inputs: MotionInputs, dt_s: float) -> MotionOutput:
        self.state, out = step(self.state, inputs, self.params, self.geometry, dt_s)
        return out

    def reset(self) -> None:
        self.state = MotionState()
