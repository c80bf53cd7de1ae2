"""The emulated autopilot: arming, modes, mission and parameter stores, outputs, GCS failsafe.

It answers messages addressed to it (system 1, component 1) and keeps the state the telemetry
reports. Vehicle behaviour (RC override timeout) runs on simulated time; protocol timing and
the GCS heartbeat age run on the link clock (wall time), as a ground station lives in wall time.
The companion drives the mission: the autopilot stores it, reports MISSION_CURRENT, and takes
the companion's MISSION_CURRENT as the new current item.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from companion.clock import Clock
from companion.frames import GeoPoint
from sitl_bridge.mavlink import commands
from sitl_bridge.mavlink import servo_outputs as so
from sitl_bridge.mavlink.ap_params import ParamServer
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.mavlink.mission import FENCE, MISSION, RALLY, MissionServer, MissionTiming, Reply
from sitl_bridge.mavlink.modes import (
    Flavour,
    Mode,
    ModeError,
    Role,
    base_mode_flags,
    mode_by_custom,
    mode_for_role,
)
from sitl_bridge.mavlink.streams import Scheduler
from sitl_bridge.mavlink.telemetry import Snapshot, Status

__all__ = ["Autopilot", "Outputs", "SensorHealth"]

log = logging.getLogger(__name__)

_MISSION_MESSAGES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_CLEAR_ALL",
        "MISSION_ACK",
    }
)
_PARAM_MESSAGES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
_FUNCTION_PARAMS = {n: f"SERVO{n}_FUNCTION" for n in range(1, so.OUTPUTS + 1)}  # built once
RC_IGNORE = 65535  # RC_CHANNELS_OVERRIDE: leave this channel as it is
RC_RELEASE_HIGH = 65534  # channels 9-18: give the channel back to the receiver


@dataclass(frozen=True)
class Outputs:
    """Side throttles in [-1, 1] the autopilot drives, or None where it drives nothing."""

    left: float | None
    right: float | None


@dataclass(frozen=True)
class SensorHealth:
    """What the pre-arm checks look at, refreshed every tick by the bridge."""

    gps_fix_type: int
    battery_remaining_frac: float


class Autopilot:
    def __init__(
        self,
        flavour: Flavour,
        params: BridgeParams,
        home: GeoPoint,
        link_clock: Clock,
        mission_capacity: int | None = None,
    ) -> None:
        self.flavour = flavour
        self.home = home
        self._link_clock = link_clock
        m = params.mission
        ap = flavour is Flavour.ARDUPILOT
        timing = MissionTiming(
            m.ardupilot_retry_s if ap else m.px4_retry_s,
            m.ardupilot_timeout_s if ap else m.px4_timeout_s,
        )
        capacity = {
            MISSION: mission_capacity or m.capacity,
            FENCE: m.fence_capacity,
            RALLY: m.rally_capacity,
        }
        self.missions = MissionServer(capacity, timing, link_clock, flavour)
        self.params = ParamServer(flavour, so.boot_params(params.outputs) if ap else {})
        self._wheel_outputs = (params.outputs.left_output, params.outputs.right_output)
        self.armed = False
        self.mode: Mode = mode_for_role(flavour, Role.HOLD)
        self.mission_running = False
        self.guided_target: GeoPoint | None = None
        self.servo_pwm_us = [0] * so.OUTPUTS  # ArduPilot DO_SET_SERVO values, 0 = none
        self._servo_rc_in_us = [0] * so.OUTPUTS  # the passthrough's RC input when set
        self.actuator: list[float | None] = [None] * 6  # PX4 DO_SET_ACTUATOR set 1
        self.rc_override_us: dict[int, int] = {}  # channel (1-based) -> PWM, live overrides
        self._rc_override_t_s: dict[int, float] = {}  # channel -> when last set (simulated)
        self.health = SensorHealth(0, 1.0)
        self.now_s = 0.0  # simulated time, set by the bridge each tick
        self._last_gcs_heartbeat_s: float | None = None
        self.gcs_failsafe = False
        self.snapshot: Snapshot | None = None  # the latest, for MAV_CMD_REQUEST_MESSAGE

    # --- state the telemetry reports ------------------------------------------------------------

    def status(self) -> Status:
        if self.gcs_failsafe:
            system_status = mav.MAV_STATE_CRITICAL
        else:
            system_status = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        pwm = tuple(self.output_pwm_us())
        return Status(
            mav_autopilot=self.flavour.mav_autopilot,
            base_mode=base_mode_flags(self.mode, self.armed),
            custom_mode=self.mode.custom_mode,
            system_status=system_status,
            armed=self.armed,
            mission_seq=self.missions.current_seq,
            mission_total=len(self.missions.items()),
            mission_running=self.mode.role is Role.AUTO and self.armed,
            mission_complete=self.missions.complete,
            servo_pwm_us=pwm,
            guided_target=self.guided_target
            if self.mode.role in (Role.GUIDED, Role.OFFBOARD)
            else None,
        )

    def output_pwm_us(self) -> list[int]:
        """PWM on the 16 outputs (0 = no pulse). ArduPilot: each as its SERVOn_FUNCTION says
        (servo_outputs.py); PX4: trim when disarmed, else the actuator set on outputs 1 and 3."""
        if self.flavour is Flavour.PX4:
            if not self.armed:
                return [so.NEUTRAL_PWM_US if i in (0, 2) else 0 for i in range(so.OUTPUTS)]
            out = [0] * so.OUTPUTS
            for i, value in ((0, self.actuator[0]), (2, self.actuator[1])):
                if value is not None:
                    out[i] = round(so.NEUTRAL_PWM_US + so.SPAN_PWM_US * value)
            return out
        mixed = self._mixed_pwm()
        return [self._pwm(n, self.function(n), mixed) for n in range(1, so.OUTPUTS + 1)]

    def function(self, output: int) -> int:
        """SERVOn_FUNCTION of an ArduPilot output (1-based)."""
        return int(self.params.get(_FUNCTION_PARAMS[output]))

    def _mixed_pwm(self) -> tuple[int, int] | None:
        """The rover mixer's (left, right) PWM: it drives them in MANUAL only (servo_outputs)."""
        return so.mixer_pwm(self.rc_override_us) if self.mode.role is Role.MANUAL else None

    def _pwm(self, output: int, function: int, mixed: tuple[int, int] | None) -> int:
        """An ArduPilot output's PWM (`so.output_pwm`) with its DO_SET_SERVO value, if any."""
        pwm = self.servo_pwm_us[output - 1]
        servo = so.ServoState(pwm, self._servo_rc_in_us[output - 1]) if pwm else None
        return so.output_pwm(output, function, self.armed, mixed, self.rc_override_us, servo)

    def outputs(self) -> Outputs:
        """Side throttles the wheels get from the autopilot (autopilot-outputs backend), or None
        for a side it does not drive. ArduPilot: the PWM of the outputs wired to the RoboClaws'
        RC inputs (`outputs.left_output`/`right_output`), read as the RoboClaw reads it,
        throttle = (PWM − 1500)/500; a throttle output of the rover's mixer counts only while
        armed (disarmed it holds trim and the companion's own drives are not overridden).
        PX4: DO_SET_ACTUATOR 1 and 2 while armed."""
        if self.flavour is Flavour.PX4:
            if not self.armed:
                return Outputs(None, None)
            return Outputs(self.actuator[0], self.actuator[1])
        mixed = self._mixed_pwm()
        sides: list[float | None] = []
        for output in self._wheel_outputs:  # only these two of the 16 (every tick)
            function = self.function(output)
            value = self._pwm(output, function, mixed)
            mixer = function in (so.THROTTLE_LEFT, so.THROTTLE_RIGHT)
            if value == 0 or (mixer and not self.armed):
                sides.append(None)
            else:
                sides.append(max(-1.0, min(1.0, (value - so.NEUTRAL_PWM_US) / so.SPAN_PWM_US)))
        return Outputs(sides[0], sides[1])

    def set_servo(self, output: int, pwm_us: int) -> bool:
        """MAV_CMD_DO_SET_SERVO on an ArduPilot output: False (and nothing set) when its
        function is one the firmware refuses (AP_ServoRelayEvents::do_set_servo)."""
        function = self.function(output)
        if not so.set_servo_allowed(function):
            return False
        self.servo_pwm_us[output - 1] = pwm_us
        channel = so.passthrough_channel(function, output)
        self._servo_rc_in_us[output - 1] = (
            self.rc_override_us.get(channel, 0) if channel is not None else 0
        )
        return True

    # --- message handling -----------------------------------------------------------------------

    def handle(self, msg: mav.MAVLink_message, scheduler: Scheduler) -> list[Reply]:
        """Answer one message addressed to the autopilot (or broadcast); `scheduler` is the
        telemetry schedule of the link it came from (stream rates are per link)."""
        kind = msg.get_type()
        if kind in _MISSION_MESSAGES:
            return self.missions.handle(msg)
        if kind in _PARAM_MESSAGES:
            return self.params.handle(msg)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return commands.handle(self, msg, scheduler)
        if kind == "SET_MODE":
            return commands.set_mode_message(self, msg)
        if kind == "MISSION_SET_CURRENT":
            return self._set_current(msg.seq)
        if kind == "RC_CHANNELS_OVERRIDE" and self.flavour is Flavour.ARDUPILOT:
            self._rc_override(msg)
            return []
        if kind == "SET_POSITION_TARGET_GLOBAL_INT":
            return self._position_target(msg)
        if kind == "FILE_TRANSFER_PROTOCOL" and msg.target_component in (0, 1):
            return [commands.ftp_nak(msg)]
        if kind == "REQUEST_DATA_STREAM" and self.flavour is Flavour.ARDUPILOT:
            commands.request_data_stream(scheduler, msg)
            return []
        return []

    def observe(self, msg: mav.MAVLink_message, from_gcs: bool) -> list[Reply]:
        """Watch traffic not addressed to us: GCS heartbeats, the companion's mission progress
        (its MISSION_ITEM_REACHED of the final item completes the mission)."""
        kind = msg.get_type()
        if kind == "HEARTBEAT" and from_gcs and msg.type == mav.MAV_TYPE_GCS:
            self._last_gcs_heartbeat_s = self._link_clock.now_s()
            if self.gcs_failsafe:
                self.gcs_failsafe = False
                return [self.text(mav.MAV_SEVERITY_INFO, "GCS Failsafe Cleared")]
        if kind == "MISSION_CURRENT" and not from_gcs:
            self.missions.set_current(msg.seq)
        if kind == "MISSION_ITEM_REACHED" and not from_gcs:
            self.missions.mark_reached(msg.seq)
        return []

    def _position_target(self, msg: mav.MAVLink_message) -> list[Reply]:
        """A GUIDED (ArduPilot) or OFFBOARD (PX4) position target; ignored in other modes, as
        the firmware ignores it. The companion reads it back in POSITION_TARGET_GLOBAL_INT."""
        if self.mode.role not in (Role.GUIDED, Role.OFFBOARD):
            return []
        if msg.type_mask & 0b111:  # x, y or z flagged "ignore": not a position target
            return []
        lat, lon = msg.lat_int * 1e-7, msg.lon_int * 1e-7
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return [self.text(mav.MAV_SEVERITY_WARNING, "Position target out of range")]
        self.guided_target = GeoPoint(lat, lon, msg.alt)
        return []

    def _set_current(self, seq: int) -> list[Reply]:
        if not self.missions.set_current(seq):
            return [self.text(mav.MAV_SEVERITY_WARNING, f"Mission item {seq} does not exist")]
        total = len(self.missions.items())
        return [Reply(mav.MAVLink_mission_current_message(seq, total, 0, 0))]

    def _rc_override(self, msg: mav.MAVLink_message) -> None:
        """GCS_MAVLINK::handle_rc_channels_override: only from SYSID_MYGCS; channels 1-8:
        UINT16_MAX leaves a channel, 0 releases it; channels 9-18: 0 and UINT16_MAX leave it,
        UINT16_MAX − 1 releases it. Each channel's timeout runs from its own last value."""
        if msg.get_srcSystem() != int(self.params.get("SYSID_MYGCS")):
            return  # "Only accept control from our gcs"
        for ch in range(1, 19):
            value = getattr(msg, f"chan{ch}_raw", RC_IGNORE)
            release = RC_RELEASE_HIGH if ch > 8 else 0
            if value == release:
                self.rc_override_us.pop(ch, None)
                self._rc_override_t_s.pop(ch, None)
            elif value not in (0, RC_IGNORE):
                self.rc_override_us[ch] = value
                self._rc_override_t_s[ch] = self.now_s

    # --- periodic work --------------------------------------------------------------------------

    def update(self, now_s: float, health: SensorHealth) -> list[Reply]:
        """Once per tick: mission retries, RC override timeout, GCS failsafe."""
        self.now_s = now_s
        self.health = health
        out = self.missions.update()
        if self.flavour is Flavour.ARDUPILOT:
            self._expire_rc_overrides(now_s)
        out.extend(self._check_gcs_failsafe())
        return out

    def _expire_rc_overrides(self, now_s: float) -> None:
        timeout_s = self.params.get("RC_OVERRIDE_TIME")
        for ch, t_s in list(self._rc_override_t_s.items()):
            if not so.override_active(t_s, now_s, timeout_s):
                del self.rc_override_us[ch], self._rc_override_t_s[ch]
        # A DO_SET_SERVO value on a passthrough output lasts until its RC input moves.
        for output in range(1, so.OUTPUTS + 1):
            channel = so.passthrough_channel(self.function(output), output)
            if channel is None:
                continue
            if self.rc_override_us.get(channel, 0) != self._servo_rc_in_us[output - 1]:
                self.servo_pwm_us[output - 1] = 0

    def _check_gcs_failsafe(self) -> list[Reply]:
        """GCS heartbeat lost while armed: ArduPilot FS_GCS_ENABLE/FS_TIMEOUT/FS_ACTION,
        PX4 NAV_DLL_ACT/COM_DL_LOSS_T. The reliability layer relies on this hook."""
        if self.gcs_failsafe or not self.armed or self._last_gcs_heartbeat_s is None:
            return []
        if self.flavour is Flavour.ARDUPILOT:
            enabled = self.params.get("FS_GCS_ENABLE") > 0
            timeout_s = self.params.get("FS_TIMEOUT")
            action = {1: Role.RTL, 2: Role.HOLD, 3: Role.RTL, 4: Role.HOLD}.get(
                int(self.params.get("FS_ACTION"))
            )
        else:
            enabled = self.params.get("NAV_DLL_ACT") > 0
            timeout_s = self.params.get("COM_DL_LOSS_T")
            action = {1: Role.HOLD, 2: Role.RTL}.get(int(self.params.get("NAV_DLL_ACT")))
        age_s = self._link_clock.now_s() - self._last_gcs_heartbeat_s
        if not enabled or age_s <= timeout_s:
            return []
        self.gcs_failsafe = True
        log.warning("GCS heartbeat lost for %.1f s: failsafe", age_s)
        out = [self.text(mav.MAV_SEVERITY_CRITICAL, "Failsafe: GCS heartbeat lost")]
        if action is None:
            self.disarm()
        else:
            self.set_mode(mode_for_role(self.flavour, action))
            self.clear_outputs()
        return out

    # --- actions the commands call --------------------------------------------------------------

    def set_mode(self, mode: Mode) -> str | None:
        """None when the mode is entered, else the reason it is refused."""
        if mode.role is Role.AUTO and not self._mission_has_nav_items():
            return "no mission"
        if mode.role is Role.INITIALISING:
            return "not a selectable mode"
        if mode != self.mode:
            log.info("mode %s -> %s", self.mode.name, mode.name)
        self.mode = mode
        return None

    def set_mode_custom(self, custom_mode: int) -> str | None:
        try:
            mode = mode_by_custom(self.flavour, custom_mode)
        except ModeError as exc:
            return str(exc)
        return self.set_mode(mode)

    def _mission_has_nav_items(self) -> bool:
        # ArduPilot's item 0 is home; PX4 counts from item 0.
        first = 1 if self.flavour is Flavour.ARDUPILOT else 0
        return len(self.missions.items()) > first

    def prearm_failure(self) -> str | None:
        if self.flavour is Flavour.ARDUPILOT:
            checks = self.params.get("ARMING_CHECK") != 0
            need_gps = checks
        else:
            checks = True
            need_gps = self.params.get("COM_ARM_WO_GPS") == 0
        if need_gps and self.health.gps_fix_type < 3:
            return "GPS: no 3D fix"
        if checks and self.health.battery_remaining_frac <= 0.0:
            return "Battery: empty"
        if checks and self.gcs_failsafe:
            return "GCS failsafe active"
        return None

    def arm(self) -> None:
        if not self.armed:
            log.info("armed")
        self.armed = True

    def disarm(self) -> None:
        if self.armed:
            log.info("disarmed")
        self.armed = False
        self.clear_outputs()

    def clear_outputs(self) -> None:
        """Disarm or failsafe: PX4's actuator set goes to its disarmed values. ArduPilot keeps
        its DO_SET_SERVO values and RC overrides (its throttle outputs go to trim when
        disarmed, its passthrough outputs pass on; an override ends with RC_OVERRIDE_TIME)."""
        self.actuator = [None] * 6

    def text(self, severity: int, text: str) -> Reply:
        return Reply(mav.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0))
