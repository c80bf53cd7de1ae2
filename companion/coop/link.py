"""One MAVLink link of the cooperation service: to the rover's autopilot or to the drone's.

Keeps the vehicle's latest position (GLOBAL_POSITION_INT, NED about a reference point), its
heartbeat (flavour, mode, armed), and when each arrived on the injected clock; sends targets
and commands in MAVLink's wire units. Both sides speak MAVLink 2 over pymavlink; URLs are
udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial device (the drone's telemetry radio).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

from companion.clock import Clock
from companion.coop.core import DroneTarget, VehicleFix
from companion.frames import GeoPoint, geodetic_from_ned, ned_from_geodetic
from companion.link.autopilot import open_connection
from companion.link.modes import Flavour, flavour_from_autopilot
from companion.wire_units import deg_from_degE7, degE7_from_deg

__all__ = ["HeartbeatInfo", "VehicleLink"]

log = logging.getLogger(__name__)

AUTOPILOT_COMPONENT = 1
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_REQUEST_MESSAGE = 512
HOME_POSITION_ID = 242
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
# POSITION_TARGET_TYPEMASK: ignore acceleration (6-8), yaw (10) and yaw rate (11) always.
_IGNORE_ACCEL_YAW = 0b1101_1100_0000
_IGNORE_POSITION = 0b111
_IGNORE_VELOCITY = 0b111_000


@dataclass(frozen=True)
class HeartbeatInfo:
    flavour: Flavour
    custom_mode: int
    armed: bool
    mav_type: int


class VehicleLink:
    """The link to one vehicle (`sysid`), as our (`our_sysid`, `our_component`)."""

    def __init__(
        self,
        name: str,
        url: str,
        sysid: int,
        our_sysid: int,
        our_component: int,
        clock: Clock,
        heartbeat_type: int,
    ) -> None:
        self.name = name
        self.sysid = sysid
        self._clock = clock
        self._heartbeat_type = heartbeat_type
        self._conn: Any = open_connection(url, 115200, our_sysid)
        self._conn.mav.srcComponent = our_component
        self.position: GeoPoint | None = None
        self.velocity_ned_mps = (0.0, 0.0, 0.0)
        self.position_t_s: float | None = None
        self.time_boot_s: float | None = None  # the vehicle's clock, from its last message
        self.home: GeoPoint | None = None
        self.heartbeat: HeartbeatInfo | None = None

    @property
    def mav(self) -> Any:
        """The link's MAVLink sender, for messages this class does not wrap."""
        return self._conn.mav

    def fileno(self) -> int | None:
        fd = getattr(self._conn, "fd", None)
        return int(fd) if fd is not None else None

    def poll(self) -> list[Any]:
        """Every message waiting (non-blocking); those from the vehicle update its state."""
        out: list[Any] = []
        while True:
            try:
                msg = self._conn.recv_match(blocking=False)
            except (OSError, ValueError) as exc:
                log.warning("%s link read failed: %s", self.name, exc)
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            out.append(msg)
            if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() == AUTOPILOT_COMPONENT:
                self._observe(msg)
        return out

    def _observe(self, msg: Any) -> None:
        kind = msg.get_type()
        if hasattr(msg, "time_boot_ms"):
            self.time_boot_s = msg.time_boot_ms / 1000.0
        if kind == "GLOBAL_POSITION_INT":
            self.position = GeoPoint(
                deg_from_degE7(msg.lat), deg_from_degE7(msg.lon), msg.alt / 1000.0
            )
            self.velocity_ned_mps = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
            self.position_t_s = self._clock.now_s()
        elif kind == "HOME_POSITION":
            self.home = GeoPoint(
                deg_from_degE7(msg.latitude), deg_from_degE7(msg.longitude), msg.altitude / 1000.0
            )
        elif kind == "HEARTBEAT":
            self.heartbeat = HeartbeatInfo(
                flavour_from_autopilot(msg.autopilot),
                int(msg.custom_mode),
                bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
                int(msg.type),
            )

    def fix(self, reference: GeoPoint) -> VehicleFix | None:
        """The vehicle's last position, north/east about `reference`, height above it."""
        if self.position is None:
            return None
        n, e, d = ned_from_geodetic(self.position, reference)
        vn, ve, _ = self.velocity_ned_mps
        return VehicleFix(n, e, -d, vn, ve)

    def age_s(self) -> float:
        if self.position_t_s is None:
            return math.inf
        return self._clock.now_s() - self.position_t_s

    # --- sending -------------------------------------------------------------------------------

    def send_heartbeat(self) -> None:
        # MAV_AUTOPILOT_INVALID 8, MAV_STATE_ACTIVE 4.
        self._conn.mav.heartbeat_send(self._heartbeat_type, 8, 0, 0, 4)

    def command(self, command: int, *params: float, component: int = AUTOPILOT_COMPONENT) -> None:
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self._conn.mav.command_long_send(self.sysid, component, command, 0, *p)

    def set_mode(self, flavour: Flavour, custom_mode: int) -> None:
        if flavour is Flavour.PX4:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            self.command(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        else:
            self.command(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def request_home(self) -> None:
        self.command(MAV_CMD_REQUEST_MESSAGE, HOME_POSITION_ID)

    def send_ground_target(
        self, reference: GeoPoint, north_m: float, east_m: float, component: int
    ) -> None:
        """A position target on the ground (the rover's companion drives there)."""
        point = geodetic_from_ned(north_m, east_m, 0.0, reference)
        mask = _IGNORE_ACCEL_YAW | _IGNORE_VELOCITY
        self._position_target(point, 0.0, (0.0, 0.0, 0.0), mask, component)

    def send_drone_target(self, reference: GeoPoint, target: DroneTarget) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT, height relative to home (GLOBAL_RELATIVE_ALT_INT)."""
        mask = _IGNORE_ACCEL_YAW
        if target.position_ne_m is None:
            # Velocity alone (position ignored, as ArduCopter and PX4 need for a velocity
            # target): the height is held through the vertical velocity, 1/s on its error.
            mask |= _IGNORE_POSITION
            point = reference
        else:
            mask |= 0 if target.velocity_ne_mps is not None else _IGNORE_VELOCITY
            point = geodetic_from_ned(*target.position_ne_m, 0.0, reference)
        vn, ve = target.velocity_ne_mps or (0.0, 0.0)
        vd = 0.0
        if target.position_ne_m is None and self.position is not None:
            height = self.position.alt_m - reference.alt_m
            vd = height - target.height_m  # down-positive; the drone caps it
        self._position_target(point, target.height_m, (vn, ve, vd), mask, AUTOPILOT_COMPONENT)

    def _position_target(
        self,
        point: GeoPoint,
        rel_alt_m: float,
        vel_ned_mps: tuple[float, float, float],
        mask: int,
        component: int,
    ) -> None:
        t_ms = round(self._clock.now_s() * 1000.0) & 0xFFFFFFFF
        self._conn.mav.set_position_target_global_int_send(
            t_ms,
            self.sysid,
            component,
            MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mask,
            degE7_from_deg(point.lat_deg),
            degE7_from_deg(point.lon_deg),
            rel_alt_m,
            *vel_ned_mps,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        )

    def statustext(self, severity: int, text: str) -> None:
        self._conn.mav.statustext_send(severity, text.encode()[:50])

    def command_ack(self, command: int, result: int, target: tuple[int, int]) -> None:
        self._conn.mav.command_ack_send(command, result, 0, 0, target[0], target[1])

    def close(self) -> None:
        self._conn.close()
