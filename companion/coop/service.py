"""The cooperation service inside the companion: the drone link, the pure core, the commands.

The companion ticks it once per control tick on its own clock (lockstep in SITL) with what it
knows of its rover (`RoverView`: the navigation state, the autopilot link, the downloaded
geofence). Every 1/`link.update_rate_hz` it steps the core (companion.coop.core) and acts:
the drone's target goes to the drone's autopilot over the drone link (GUIDED on ArduCopter,
OFFBOARD on PX4, asked for until reported), every text goes to the GCS through `say`, and the
rover's part comes back to the companion as a `RoverOrder` (drive to a point, or hold), which
the runtime feeds into its own goal path (companion.runtime.coop_binding).

Commands (README.md), answered with the protocol's result codes:
  MAV_CMD_DO_FOLLOW (32): param1 = the drone's system id → rover follows drone; 0 → stop.
  MAV_CMD_USER_1 (31010), the cooperation command: param1 = a `CoopCommand` code.
ACCEPTED; DENIED for a start while the drone link is down, or a DO_FOLLOW of a system other
than the drone; UNSUPPORTED for a code that names no behaviour.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from companion.clock import Clock
from companion.coop import core
from companion.coop import geometry as geo
from companion.coop.core import Behaviour, CoopInputs, CoopOutput, CoopState, VehicleFix
from companion.coop.link import VehicleLink
from companion.coop.params import CoopParams
from companion.frames import GeoPoint
from companion.link.modes import Flavour
from companion.mission.fence import Fence

__all__ = [
    "ARDUCOPTER_GUIDED",
    "MAV_CMD_COOP",
    "MAV_CMD_DO_FOLLOW",
    "MAV_RESULT_ACCEPTED",
    "MAV_RESULT_DENIED",
    "MAV_RESULT_UNSUPPORTED",
    "PX4_OFFBOARD",
    "CoopCommand",
    "CoopService",
    "Record",
    "RoverOrder",
    "RoverView",
]

log = logging.getLogger(__name__)

MAV_CMD_DO_FOLLOW = 32
MAV_CMD_COOP = 31010  # MAV_CMD_USER_1: a user command, not shown as a waypoint by a GCS
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 2, 3
ARDUCOPTER_GUIDED = 4
PX4_OFFBOARD = 6 << 16  # main mode OFFBOARD in PX4's custom_mode


class CoopCommand(enum.IntEnum):
    """param1 of MAV_CMD_USER_1 (the cooperation command)."""

    STOP = 0
    MEET_MIDPOINT = 1
    MEET_MIN_TIME = 2
    DRONE_FOLLOWS_ROVER = 3
    ROVER_FOLLOWS_DRONE = 4


_COMMANDED = {
    CoopCommand.STOP: Behaviour.OFF,
    CoopCommand.MEET_MIDPOINT: Behaviour.MEET_MIDPOINT,
    CoopCommand.MEET_MIN_TIME: Behaviour.MEET_MIN_TIME,
    CoopCommand.DRONE_FOLLOWS_ROVER: Behaviour.DRONE_FOLLOWS_ROVER,
    CoopCommand.ROVER_FOLLOWS_DRONE: Behaviour.ROVER_FOLLOWS_DRONE,
}
_DRIVES_ROVER = (Behaviour.ROVER_FOLLOWS_DRONE, Behaviour.MEET_MIDPOINT, Behaviour.MEET_MIN_TIME)
_MOVES_DRONE = (Behaviour.DRONE_FOLLOWS_ROVER, Behaviour.MEET_MIDPOINT, Behaviour.MEET_MIN_TIME)


@dataclass(frozen=True)
class RoverView:
    """What the companion knows of its own rover this tick."""

    t_s: float
    reference: GeoPoint | None  # the rover's home: the NED origin of both vehicles
    fix: VehicleFix | None  # None: no valid position
    connected: bool  # the autopilot link
    fence: Fence


@dataclass(frozen=True)
class RoverOrder:
    """The rover's part: drive to `target_ne_m`, or hold where it is. `speed_mps` None: the
    companion's cruise speed; `stop_at_target` False: drive through the target (a moving aim
    point, re-sent each update) rather than stop there."""

    target_ne_m: geo.Point | None
    hold: bool
    speed_mps: float | None = None
    stop_at_target: bool = True


@dataclass(frozen=True)
class Record:
    """One update, for logs and tests."""

    t_s: float
    behaviour: Behaviour
    rover_ne_m: geo.Point | None
    drone_ne_m: geo.Point | None
    output: CoopOutput


class CoopService:
    def __init__(
        self,
        params: CoopParams,
        drone: VehicleLink,
        clock: Clock,
        say: Callable[[int, str], None],
    ) -> None:
        self.params = params
        self.drone = drone
        self.clock = clock
        self._say = say
        self.state = CoopState()
        self.last: Record | None = None
        self.texts: list[tuple[float, str]] = []  # every text said, with its time
        self._rover_seen_s: float | None = None
        self._next_update_s = -math.inf
        self._next_heartbeat_s = -math.inf
        self._next_mode_s = -math.inf
        self._pending: RoverOrder | None = None  # an order made outside an update (a stop)
        self._reference: GeoPoint | None = None  # the rover's home, of the latest tick

    @property
    def behaviour(self) -> Behaviour:
        return self.state.behaviour

    @property
    def drives_rover(self) -> bool:
        return self.state.behaviour in _DRIVES_ROVER and self.state.met_t_s is None

    def drone_link_up(self) -> bool:
        return self.drone.age_s() <= self.params.link.drone_timeout_s

    # --- commands -----------------------------------------------------------------------------

    def command(self, command: int, param1: float) -> int:
        """Start or stop a behaviour by MAVLink command; the MAV_RESULT to answer with."""
        code = round(param1) if math.isfinite(param1) else -1
        if command == MAV_CMD_DO_FOLLOW:
            if code == 0:
                return self.start(Behaviour.OFF)
            if code != self.params.vehicles.drone_sysid:
                return MAV_RESULT_DENIED  # a system we have no link to
            return self.start(Behaviour.ROVER_FOLLOWS_DRONE)
        if command == MAV_CMD_COOP:
            if code not in CoopCommand._value2member_map_:
                return MAV_RESULT_UNSUPPORTED
            return self.start(_COMMANDED[CoopCommand(code)])
        return MAV_RESULT_UNSUPPORTED

    def start(self, behaviour: Behaviour, why: str = "by command") -> int:
        """Start `behaviour` (OFF stops the one running); DENIED while the drone link is down."""
        if behaviour is not Behaviour.OFF and not self.drone_link_up():
            self.say(core.SEVERITY_WARNING, f"coop: {behaviour.value} refused: no drone link")
            return MAV_RESULT_DENIED
        if self.state.behaviour is not Behaviour.OFF and behaviour is not self.state.behaviour:
            reason = why if behaviour is Behaviour.OFF else f"switching to {behaviour.value}"
            self.state, out = core.stop(self.state, reason)
            self._act(out)
        if behaviour is not Behaviour.OFF and behaviour is not self.state.behaviour:
            self.state = core.start(behaviour, self.clock.now_s())
            self._next_update_s = -math.inf
            self._next_mode_s = -math.inf
        return MAV_RESULT_ACCEPTED

    def release(self, why: str) -> None:
        """Stop the behaviour and leave the rover to whoever drives it now (no hold order):
        a GCS target sent to the companion takes over."""
        if self.state.behaviour is Behaviour.OFF:
            return
        self.say(core.SEVERITY_WARNING, f"coop: {self.state.behaviour.value} stopped: {why}")
        self.state = CoopState()
        self._pending = None

    # --- the tick -----------------------------------------------------------------------------

    def tick(self, rover: RoverView) -> RoverOrder | None:
        """Read the drone link; when due, one step of the core and its actions. The rover's
        order when it changes this tick, else None."""
        self.drone.poll()
        self._reference = rover.reference
        now = rover.t_s
        lp = self.params.link
        if now >= self._next_heartbeat_s:
            self.drone.send_heartbeat()
            self._next_heartbeat_s = now + 1.0 / lp.heartbeat_rate_hz
        if rover.fix is not None and rover.connected:
            self._rover_seen_s = now
        order, self._pending = self._pending, None
        if now < self._next_update_s:
            return order
        self._next_update_s = now + 1.0 / lp.update_rate_hz
        ref = rover.reference
        drone_fix = self.drone.fix(ref) if ref is not None else None
        rover_age = math.inf if self._rover_seen_s is None else now - self._rover_seen_s
        inputs = CoopInputs(now, rover.fix, drone_fix, rover_age, self.drone.age_s(), rover.fence)
        behaviour = self.state.behaviour
        self.state, out = core.step(self.state, inputs, self.params)
        self._act(out)
        if self.state.behaviour in _MOVES_DRONE:
            self._drone_mode(now)
        self.last = Record(
            now,
            behaviour,
            rover.fix.ne if rover.fix else None,
            drone_fix.ne if drone_fix else None,
            out,
        )
        order, self._pending = self._pending or order, None
        return order

    def _drone_mode(self, now: float) -> None:
        """The drone in the mode that takes external targets, asked until it reports it:
        GUIDED (ArduCopter), OFFBOARD (PX4, which enters it once setpoints stream)."""
        hb = self.drone.heartbeat
        if hb is None or now < self._next_mode_s:
            return
        self._next_mode_s = now + self.params.link.mode_retry_s
        wanted = PX4_OFFBOARD if hb.flavour is Flavour.PX4 else ARDUCOPTER_GUIDED
        if hb.custom_mode != wanted:
            self.drone.set_mode(hb.flavour, wanted)

    def _act(self, out: CoopOutput) -> None:
        for severity, text in out.texts:
            self.say(severity, text)
        if out.rover_hold:
            self._pending = RoverOrder(None, True)
        elif out.rover_target_ne_m is not None:
            self._pending = RoverOrder(
                out.rover_target_ne_m, False, out.rover_speed_mps, out.rover_stop_at_target
            )
        if out.drone_target is not None and self._reference is not None:
            self.drone.send_drone_target(self._reference, out.drone_target)

    def say(self, severity: int, text: str) -> None:
        log.info("%s", text)
        self.texts.append((self.clock.now_s(), text))
        self._say(severity, text)

    def close(self) -> None:
        self.drone.close()
