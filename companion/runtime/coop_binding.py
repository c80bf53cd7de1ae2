"""The rover–drone cooperation in the companion's loop (companion.coop, issue 10).

`open_coop(drone_url, params_dir, clock, autopilot_sysid)` opens the second MAVLink link, to
the drone's autopilot, beside the rover's. The runtime then calls, on its own clock:

- `on_message(msg)` for each message of the autopilot link: MAV_CMD_DO_FOLLOW and the
  cooperation command (MAV_CMD_USER_1) addressed to the companion (its system, component 191)
  are answered here with COMMAND_ACK; while a behaviour drives the rover, the autopilot's echo
  of its own GUIDED target is not taken as a new target, and a GCS's target stops the behaviour
  and is driven as usual (the person at the GCS takes over). False: the runtime's GUIDED
  input must not see the message.
- `tick(t_s, nav, reference, mode, fence, target)` each control tick, before the activity is
  chosen: the rover's target as the runtime's own `GuidedTarget` (the goal path, the fence
  check and the guidance that follow are the runtime's), None to hold; the autopilot is asked
  for GUIDED (PX4: AUTO.LOITER, where the companion drives fresh targets) while a behaviour
  drives the rover, and for HOLD when one stops.

Targets are not announced one by one (they change every update while following): the service
says a behaviour's start, stop, meeting and fence moves.

The parameters are the GCS's (`CO_*`, component 191, `companion.runtime.cores`): `bind` takes
the registry's live set and each tick uses what it holds, so a follow standoff or a meeting
gain set from a ground station applies at once; the drone's system id and the link rates are
read when the drone link opens (a restart applies them).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from companion.clock import Clock
from companion.coop.core import VehicleFix
from companion.coop.link import VehicleLink
from companion.coop.params import CoopParams
from companion.coop.service import MAV_CMD_COOP, MAV_CMD_DO_FOLLOW, CoopService, RoverView
from companion.frames import GeoPoint
from companion.link.autopilot import COMPANION_COMPONENT, MAV_TYPE_GCS, AutopilotLink
from companion.link.modes import Flavour, Mode
from companion.mission.fence import Fence
from companion.params import load_named
from companion.runtime.behaviour import MAV_CMD_DO_REPOSITION, GuidedTarget
from companion.runtime.nav import NavState

__all__ = ["RuntimeCoop", "open_coop"]

log = logging.getLogger(__name__)

MAV_SEVERITY_WARNING = 4
_COMMANDS = (MAV_CMD_DO_FOLLOW, MAV_CMD_COOP)


def open_coop(drone_url: str, params_dir: Path, clock: Clock, autopilot_sysid: int) -> RuntimeCoop:
    """The cooperation on `drone_url` with `tuning/coop.yaml` from `params_dir`.

    ParamError for a bad params file, LinkError when the link cannot be opened."""
    params = load_named("tuning/coop.yaml", CoopParams, params_dir)
    # On the drone's link the companion is its ground station: GCS heartbeats (the drone's
    # link-loss failsafe watches them), from the rover's system id and component 191.
    drone = VehicleLink(
        "drone",
        drone_url,
        params.vehicles.drone_sysid,
        autopilot_sysid,
        COMPANION_COMPONENT,
        clock,
        MAV_TYPE_GCS,
    )
    log.info("drone link %s (system %d)", drone_url, params.vehicles.drone_sysid)
    return RuntimeCoop(params, drone, clock, autopilot_sysid)


class RuntimeCoop:
    def __init__(
        self, params: CoopParams, drone: VehicleLink, clock: Clock, autopilot_sysid: int
    ) -> None:
        self._params = params  # until bound: then the service's (`params`)
        self.clock = clock
        self.sysid = autopilot_sysid
        self._drone = drone
        self.service: CoopService | None = None
        self._live: Callable[[], CoopParams] | None = None
        self._link: AutopilotLink | None = None
        self._holding = False
        self._next_mode_s = float("-inf")

    def bind(
        self,
        link: AutopilotLink,
        say: Callable[[int, str], None],
        params: Callable[[], CoopParams] | None = None,
    ) -> None:
        """Attach to the runtime's autopilot link, its STATUSTEXT announcer and, if given,
        the live parameter set (the GCS registry's)."""
        self._link = link
        self._live = params
        initial = self.params if params is None else params()
        self.service = CoopService(initial, self._drone, self.clock, say)

    @property
    def params(self) -> CoopParams:
        """The parameters in use: the service's once bound (the live set's at the last tick)."""
        return self._params if self.service is None else self.service.params

    def _bound(self) -> tuple[AutopilotLink, CoopService]:
        if self._link is None or self.service is None:
            raise RuntimeError("RuntimeCoop used before bind()")
        return self._link, self.service

    def on_message(self, msg: Any) -> bool:
        link, service = self._bound()
        kind = msg.get_type()
        to_us = getattr(msg, "target_system", None) == self.sysid and (
            getattr(msg, "target_component", None) == COMPANION_COMPONENT
        )
        if kind in ("COMMAND_LONG", "COMMAND_INT") and to_us and msg.command in _COMMANDS:
            result = service.command(msg.command, float(msg.param1))
            link.mav.command_ack_send(
                msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
            return False
        if not service.drives_rover:
            return True
        if kind == "POSITION_TARGET_GLOBAL_INT":
            return False  # the autopilot's echo of its own target, not ours
        gcs_target = kind in ("SET_POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_LOCAL_NED")
        reposition = kind in ("COMMAND_LONG", "COMMAND_INT") and (
            msg.command == MAV_CMD_DO_REPOSITION
        )
        if (gcs_target or reposition) and to_us:
            service.release("a GCS target takes over")
        return True

    def tick(
        self,
        t_s: float,
        nav: NavState,
        reference: GeoPoint | None,
        mode: Mode,
        fence: Fence,
        target: GuidedTarget | None,
    ) -> GuidedTarget | None:
        """The runtime's GUIDED target after this tick's cooperation step (module doc)."""
        link, service = self._bound()
        if self._live is not None:
            service.params = self._live()
        fix = VehicleFix(nav.north_m, nav.east_m, 0.0, *nav.vel_ne_mps) if nav.valid else None
        order = service.tick(RoverView(t_s, reference, fix, link.connected, fence))
        if order is not None and order.hold:
            if not self._holding:
                self._holding = True
                link.set_mode(Mode.HOLD)
            return None
        if order is not None and order.target_ne_m is not None:
            self._holding = False
            self._guided_mode(t_s, mode)
            n, e = order.target_ne_m
            return GuidedTarget(n, e, t_s, order.speed_mps, order.stop_at_target)
        if service.drives_rover and target is not None:
            self._guided_mode(t_s, mode)
        return target

    def _guided_mode(self, t_s: float, mode: Mode) -> None:
        """GUIDED asked of the autopilot until it reports it (PX4: AUTO.LOITER, the mode in
        which the companion drives a fresh target; see companion.runtime.behaviour)."""
        link, _ = self._bound()
        wanted = Mode.HOLD if link.flavour is Flavour.PX4 else Mode.GUIDED
        if mode is wanted or t_s < self._next_mode_s:
            return
        self._next_mode_s = t_s + self.params.link.mode_retry_s
        link.set_mode(wanted)

    def close(self) -> None:
        self._drone.close()
