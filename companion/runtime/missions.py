"""The mission service of the runtime: download, change watch, execution and GCS reporting.

Downloads the autopilot's mission when AUTO starts and whenever it changes, runs the pure
semantics (`companion.mission.semantics`) and reports progress: MISSION_ITEM_REACHED for every
item reached, MISSION_SET_CURRENT to the autopilot so its MISSION_CURRENT (what every GCS shows)
advances with the companion, STATUSTEXT for the semantics' warnings. A GCS that sets the
current item on the autopilot is followed. The final MISSION_ITEM_REACHED is the one report a
GCS ends the mission on: it is sent again every `end_report_retry_s` (at most
`end_report_attempts` in all) until the autopilot's MISSION_CURRENT says MISSION_STATE_COMPLETE.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from companion.guidance.manoeuvre import Manoeuvre
from companion.link.modes import Flavour
from companion.mission.download import MissionDownloader, MissionWatch
from companion.mission.goal import Goal, GoalKind
from companion.mission.items import MissionItem
from companion.mission.semantics import (
    MissionEvents,
    MissionInputs,
    MissionState,
    Phase,
    jump_to,
    start,
    step,
)
from companion.runtime.params import MissionParams
from companion.runtime.pipeline import ControlOutput

__all__ = ["MissionService", "stopped_at_target"]

log = logging.getLogger(__name__)

MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_INFO = 6
MISSION_STATE_COMPLETE = 5  # MISSION_CURRENT.mission_state (MAVLink 2 extension)


# The drive pipeline's "manoeuvre_index" signal: the manoeuvre's place in the enum.
_STOP_INDEX = float(list(Manoeuvre).index(Manoeuvre.STOP))


def stopped_at_target(last: ControlOutput | None) -> bool:
    """Whether guidance ended its last tick at rest on its target (the STOP manoeuvre): the
    final mission point is reached then (`companion.mission.semantics`)."""
    return last is not None and last.signals.get("manoeuvre_index") == _STOP_INDEX


@dataclass(frozen=True)
class _EndReport:
    """The final MISSION_ITEM_REACHED awaiting the autopilot's MISSION_STATE_COMPLETE."""

    seq: int
    sent_s: float
    sent: int


class MissionService:
    def __init__(
        self,
        mav: Any,
        autopilot_sysid: int,
        own_component: int,
        params: Callable[[], MissionParams],
        say: Callable[[int, str], None],
    ) -> None:
        self._mav = mav
        self._sysid = autopilot_sysid
        self._params = params
        self._say = say
        self._downloader = MissionDownloader(mav, autopilot_sysid, 1, params())
        self._watch = MissionWatch(params(), own_component)
        self.items: tuple[MissionItem, ...] | None = None
        self.state: MissionState | None = None
        self.autopilot_seq: int | None = None
        self._sent_seq: int | None = None
        self._restart = False
        self._in_auto = False
        self._awaiting_fresh = False  # AUTO started: wait for the mission as it is now
        self.reached_total = 0
        self._end: _EndReport | None = None

    # --- messages -----------------------------------------------------------------------------

    def on_message(self, msg: Any, now_s: float) -> None:
        if msg.get_srcSystem() != self._sysid or msg.get_srcComponent() != 1:
            return
        self._downloader.on_message(msg, now_s)
        self._watch.on_message(msg, self._sysid)
        if msg.get_type() == "MISSION_CURRENT":
            self.autopilot_seq = int(msg.seq)
            if self._end is not None and getattr(msg, "mission_state", 0) == MISSION_STATE_COMPLETE:
                self._end = None  # the autopilot has the end of the mission

    # --- each tick ----------------------------------------------------------------------------

    def stop(self) -> None:
        """Leaving AUTO: the next AUTO starts again from the autopilot's current item."""
        self.state = None
        self._end = None

    def tick(
        self, inputs: MissionInputs, flavour: Flavour, in_auto: bool
    ) -> tuple[Goal | None, bool]:
        """The mission's goal (None while it is not known yet) and whether it just finished."""
        now_s = inputs.t_s
        params = self._params()
        self._downloader.service(now_s)
        self._repeat_end(now_s, params)
        result = self._downloader.poll_result()
        if result is not None:
            self._awaiting_fresh = False
            if result.items is not None:
                changed = self.items is not None and result.items != self.items
                if self.items is None or changed:
                    self._restart = True
                    if changed:
                        self._say(MAV_SEVERITY_INFO, f"mission changed: {len(result.items)} items")
                self.items = result.items
                self._watch.mark_known(result.items, now_s)
            else:
                self._say(MAV_SEVERITY_WARNING, f"mission download failed: {result.error}")
                self._watch.mark_known(self.items or (), now_s)
        if in_auto and not self._in_auto:
            # AUTO starts: fetch the mission as it is now, and drive none until it is in (a copy
            # from before a fresh upload would otherwise run, or end at once, first).
            self._watch.invalidate()
            self._awaiting_fresh = True
        self._in_auto = in_auto
        wanted = in_auto or self.items is None
        if wanted and not self._downloader.busy and self._watch.due(now_s, in_auto):
            self._downloader.begin(now_s)
        if not in_auto or self.items is None or self._awaiting_fresh:
            return None, False
        first = 1 if flavour is Flavour.ARDUPILOT else 0
        if self.state is None or self._restart:
            seq = self.autopilot_seq if self.autopilot_seq is not None else first
            seq = seq if first <= seq < len(self.items) else first
            self._restart = False
            self.state, events = start(self.items, seq, inputs, params)
            self._end = None
            self._report(events, now_s)
        elif self._gcs_jumped():
            assert self.autopilot_seq is not None
            log.info("GCS set the current item to %d", self.autopilot_seq)
            self.state, events = jump_to(self.state, self.items, self.autopilot_seq, inputs, params)
            self._report(events, now_s)
        was_done = self.state.phase is Phase.DONE
        self.state, goal, events = step(self.state, self.items, inputs, params)
        self._report(events, now_s)
        return goal, events.finished and not was_done

    def _gcs_jumped(self) -> bool:
        state, seq = self.state, self.autopilot_seq
        if state is None or seq is None or self.items is None or state.phase is Phase.DONE:
            return False
        if seq in (state.seq, self._sent_seq) or not 0 <= seq < len(self.items):
            return False
        # The autopilot running its own copy of the mission may step one ahead: not a jump.
        return seq != state.seq + 1

    def _repeat_end(self, now_s: float, params: MissionParams) -> None:
        end = self._end
        if end is None or now_s < end.sent_s + params.end_report_retry_s:
            return
        if end.sent >= params.end_report_attempts:
            log.info("autopilot never said the mission is complete (end sent %d times)", end.sent)
            self._end = None
            return
        self._mav.mission_item_reached_send(end.seq)
        self._end = _EndReport(end.seq, now_s, end.sent + 1)

    def _report(self, events: MissionEvents, now_s: float) -> None:
        for seq in events.reached:
            self.reached_total += 1
            self._mav.mission_item_reached_send(seq)
            self._say(MAV_SEVERITY_INFO, f"Reached waypoint #{seq}")
        if events.current is not None:
            self._sent_seq = events.current
            self._mav.mission_set_current_send(self._sysid, 1, events.current)
        for text in events.warnings:
            self._say(MAV_SEVERITY_WARNING, text)
        if events.finished:
            self._say(MAV_SEVERITY_INFO, "Mission complete")
            if events.reached:
                self._end = _EndReport(events.reached[-1], now_s, 1)

    @property
    def hold_goal(self) -> Goal:
        return Goal(GoalKind.HOLD, None, None, 0.0, self._params().acceptance_radius_m, True)
