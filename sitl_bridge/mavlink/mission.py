"""The autopilot's mission store and the MAVLink mission protocol server, for all three plan types.

Protocol (mavlink.io services/mission): upload is MISSION_COUNT, then the autopilot asks for each
item with MISSION_REQUEST_INT and ends with MISSION_ACK; download is MISSION_REQUEST_LIST ->
MISSION_COUNT, the client asks for each item, and ends with its own ACK.

Both firmwares answer alike for a count over capacity (NO_SPACE, nothing changes), an item the
rover cannot store (the matching MAV_MISSION_* code; the upload is abandoned), a download or a
clear during an upload (DENIED / ERROR), and a stalled upload: the request for the awaited item
is repeated every `retry_s` and the upload abandoned with OPERATION_CANCELLED after `timeout_s`
without an item. They differ where a lossy link makes copies and gaps, and the server follows the
firmware it impersonates (`Flavour`):

situation                                        ArduPilot (GCS_Common.cpp,  PX4
                                                 MissionItemProtocol.cpp)    (mavlink_mission.cpp)
request retry / upload timeout                   1 s / 8 s                   0.25 s / 5 s
item other than the one requested (also a copy   INVALID_SEQUENCE, goes on   ignored
  of the one just stored)
item from another node than the uploader         DENIED                      ignored
MISSION_COUNT from another node while uploading  DENIED                      ERROR
MISSION_COUNT again from the uploader            the upload restarts         no item yet: item 0
                                                                             asked again; else
                                                                             ERROR, goes on
the final item again after a complete upload     ERROR                       ACCEPTED again
any other item with no upload in progress        ERROR                       ERROR

Neither repeats its final MISSION_ACK. A client that loses it reports a failed upload (MAVSDK:
TIMEOUT 2.5 s after its last item; QGroundControl PlanManager: "vehicle failed to send final
ack") although the vehicle stored the plan, and the user uploads again, which replaces it; PX4
also answers a client that sends the final item again.

An upload is written to the store only when complete, so a failed upload loses nothing. Item 0 is
stored as sent (ArduPilot clients put home there; the companion executes from item 1 for
ArduPilot and from item 0 for PX4). Protocol timing runs on the injected link clock, which is
wall time: a GCS retries in wall time whatever the simulation's pace.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.clock import Clock
from sitl_bridge.mavlink.mission_items import MissionItem, check_item, item_from_message
from sitl_bridge.mavlink.modes import Flavour

__all__ = ["FENCE", "MISSION", "PLAN_TYPES", "RALLY", "MissionServer", "MissionTiming", "Reply"]

log = logging.getLogger(__name__)

MISSION = mav.MAV_MISSION_TYPE_MISSION
FENCE = mav.MAV_MISSION_TYPE_FENCE
RALLY = mav.MAV_MISSION_TYPE_RALLY
PLAN_TYPES = (MISSION, FENCE, RALLY)


@dataclass(frozen=True)
class MissionTiming:
    retry_s: float  # repeat an unanswered MISSION_REQUEST_INT after this long
    timeout_s: float  # abandon an upload after this long without an item


@dataclass(frozen=True)
class Reply:
    """A message for the link the request came from."""

    message: mav.MAVLink_message


@dataclass
class _Upload:
    mission_type: int
    count: int
    partner: tuple[int, int]  # (sysid, compid) of the uploader
    items: list[MissionItem] = field(default_factory=list)
    last_receive_s: float = 0.0
    last_request_s: float = 0.0


class MissionServer:
    """Mission, fence and rally stores with their transfer state machines.

    `handle(msg)` answers one received message with the replies for its sender; `update()`
    repeats requests and abandons stalled uploads (call it every loop). Upload is one at a time
    per plan type, as ArduPilot does. `flavour` picks the firmware's answers to copies and gaps
    (the table of the module docstring).
    """

    def __init__(
        self,
        capacity: Mapping[int, int],
        timing: MissionTiming,
        clock: Clock,
        flavour: Flavour = Flavour.ARDUPILOT,
    ) -> None:
        self._capacity = dict(capacity)
        self._timing = timing
        self._clock = clock
        self._px4 = flavour is Flavour.PX4
        self._stores: dict[int, tuple[MissionItem, ...]] = {t: () for t in PLAN_TYPES}
        self._uploads: dict[int, _Upload] = {}
        # (uploader, seq of the final item) of each plan type's last complete upload: PX4
        # acknowledges that item again (only after a complete upload: PX4-Autopilot#28738).
        self._last_upload: dict[int, tuple[tuple[int, int], int]] = {}
        self.current_seq = 0
        # The executing component reported the final item reached: MISSION_CURRENT says
        # MISSION_STATE_COMPLETE (ArduPilot 4.4+) until the mission or its current item changes.
        self.complete = False
        self.generation = 0  # bumped on every change of the mission store

    def items(self, mission_type: int = MISSION) -> tuple[MissionItem, ...]:
        return self._stores[mission_type]

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < max(1, len(self._stores[MISSION])):
            return False
        if seq != self.current_seq:
            self.complete = False
        self.current_seq = seq
        return True

    def mark_reached(self, seq: int) -> bool:
        """Item `seq` reached by whoever executes the mission; True when this completes it:
        no navigation command follows it (ArduPilot's `is_nav_cmd`: id up to MAV_CMD_NAV_LAST),
        reported for the first time."""
        items = self._stores[MISSION]
        if self.complete or not 0 <= seq < len(items):
            return False
        if any(item.command <= mav.MAV_CMD_NAV_LAST for item in items[seq + 1 :]):
            return False
        self.current_seq, self.complete = seq, True
        return True

    # --- dispatch ------------------------------------------------------------------------------

    def handle(self, msg: mav.MAVLink_message) -> list[Reply]:
        kind = msg.get_type()
        mission_type = getattr(msg, "mission_type", MISSION)
        if mission_type not in PLAN_TYPES:
            # MAV_MISSION_TYPE_ALL is valid only for MISSION_CLEAR_ALL.
            if kind == "MISSION_CLEAR_ALL" and mission_type == mav.MAV_MISSION_TYPE_ALL:
                return self._clear_all(msg, PLAN_TYPES)
            return [self._ack(msg, mav.MAV_MISSION_UNSUPPORTED, mission_type)]
        if kind == "MISSION_COUNT":
            return self._count(msg, mission_type)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._item(msg, mission_type)
        if kind == "MISSION_REQUEST_LIST":
            if mission_type in self._uploads:
                return [self._ack(msg, mav.MAV_MISSION_DENIED, mission_type)]
            count = len(self._stores[mission_type])
            target = (msg.get_srcSystem(), msg.get_srcComponent())
            return [Reply(mav.MAVLink_mission_count_message(*target, count, mission_type))]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._request(msg, mission_type)
        if kind == "MISSION_CLEAR_ALL":
            return self._clear_all(msg, (mission_type,))
        if kind == "MISSION_ACK":
            return []  # the end of a download; nothing to do
        raise ValueError(f"not a mission protocol message: {kind}")

    def update(self) -> list[Reply]:
        now_s = self._clock.now_s()
        out: list[Reply] = []
        for mission_type, up in list(self._uploads.items()):
            if now_s - up.last_receive_s > self._timing.timeout_s:
                log.warning(
                    "mission upload (type %d) timed out at item %d", mission_type, len(up.items)
                )
                del self._uploads[mission_type]
                ack = mav.MAVLink_mission_ack_message(
                    *up.partner, mav.MAV_MISSION_OPERATION_CANCELLED, mission_type
                )
                out.append(Reply(ack))
            elif now_s - up.last_request_s > self._timing.retry_s:
                out.append(self._request_next(up, now_s))
        return out

    # --- upload --------------------------------------------------------------------------------

    def _count(self, msg: mav.MAVLink_message, mission_type: int) -> list[Reply]:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        busy = self._uploads.get(mission_type)
        if busy is not None and busy.partner != partner:
            refusal = mav.MAV_MISSION_ERROR if self._px4 else mav.MAV_MISSION_DENIED
            return [self._ack(msg, refusal, mission_type)]
        now_s = self._clock.now_s()
        if busy is not None and self._px4:
            # PX4 takes a repeated count as a lost first request; once items have come it
            # refuses the count as busy and goes on with the upload it has.
            busy.last_receive_s = now_s
            if busy.items:
                return [self._ack(msg, mav.MAV_MISSION_ERROR, mission_type)]
            return [self._request_next(busy, now_s)]
        # ArduPilot lets the uploader restart, with a new count (handle_mission_count).
        if msg.count > self._capacity[mission_type]:
            log.warning(
                "mission upload of %d items refused: capacity %d",
                msg.count,
                self._capacity[mission_type],
            )
            self._uploads.pop(mission_type, None)
            return [self._ack(msg, mav.MAV_MISSION_NO_SPACE, mission_type)]
        if msg.count == 0:
            self._uploads.pop(mission_type, None)
            self._commit(mission_type, ())
            return [self._ack(msg, mav.MAV_MISSION_ACCEPTED, mission_type)]
        self._last_upload.pop(mission_type, None)
        up = _Upload(mission_type, msg.count, partner, last_receive_s=now_s)
        self._uploads[mission_type] = up
        return [self._request_next(up, now_s)]

    def _item(self, msg: mav.MAVLink_message, mission_type: int) -> list[Reply]:
        up = self._uploads.get(mission_type)
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if up is None:
            if self._px4 and self._last_upload.get(mission_type) == (sender, msg.seq):
                # The final item again: the uploader lost our ACK (PX4 re-acknowledges).
                return [self._ack(msg, mav.MAV_MISSION_ACCEPTED, mission_type)]
            # No upload in progress (ArduPilot: also for a repeated final item).
            return [self._ack(msg, mav.MAV_MISSION_ERROR, mission_type)]
        if self._px4 and (msg.seq != len(up.items) or sender != up.partner):
            # PX4 drops an unexpected item and keeps asking for the one it awaits; one from
            # the uploader still shows the uploader alive (_time_last_recv).
            if sender == up.partner:
                up.last_receive_s = self._clock.now_s()
            return []
        if msg.seq != len(up.items):
            return [self._ack(msg, mav.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        if sender != up.partner:
            return [self._ack(msg, mav.MAV_MISSION_DENIED, mission_type)]
        item = item_from_message(msg)
        result = check_item(item)
        if result != mav.MAV_MISSION_ACCEPTED:
            name = mav.enums["MAV_MISSION_RESULT"][result].name
            log.warning(
                "mission item %d (command %d, frame %d) refused: %s",
                item.seq,
                item.command,
                item.frame,
                name,
            )
            del self._uploads[mission_type]
            return [self._ack(msg, result, mission_type)]
        up.items.append(item)
        now_s = self._clock.now_s()
        up.last_receive_s = now_s
        if len(up.items) == up.count:
            del self._uploads[mission_type]
            self._last_upload[mission_type] = (up.partner, up.count - 1)
            self._commit(mission_type, tuple(up.items))
            return [self._ack(msg, mav.MAV_MISSION_ACCEPTED, mission_type)]
        return [self._request_next(up, now_s)]

    def _request_next(self, up: _Upload, now_s: float) -> Reply:
        up.last_request_s = now_s
        seq = len(up.items)
        return Reply(mav.MAVLink_mission_request_int_message(*up.partner, seq, up.mission_type))

    def _commit(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        self._stores[mission_type] = items
        if mission_type == MISSION:
            self.current_seq = 0
            self.complete = False
            self.generation += 1
        log.info("stored %d items of plan type %d", len(items), mission_type)

    # --- download and clear --------------------------------------------------------------------

    def _request(self, msg: mav.MAVLink_message, mission_type: int) -> list[Reply]:
        if mission_type in self._uploads:
            return [self._ack(msg, mav.MAV_MISSION_DENIED, mission_type)]
        store = self._stores[mission_type]
        if not 0 <= msg.seq < len(store):
            return [self._ack(msg, mav.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        it = store[msg.seq]
        target = (msg.get_srcSystem(), msg.get_srcComponent())
        current = 1 if mission_type == MISSION and it.seq == self.current_seq else 0
        if msg.get_type() == "MISSION_REQUEST_INT":
            out = mav.MAVLink_mission_item_int_message(
                *target,
                it.seq,
                it.frame,
                it.command,
                current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                mission_type,
            )
        else:
            global_frame = it.frame != mav.MAV_FRAME_MISSION
            x = it.x * 1e-7 if global_frame else float(it.x)
            y = it.y * 1e-7 if global_frame else float(it.y)
            out = mav.MAVLink_mission_item_message(
                *target,
                it.seq,
                it.frame,
                it.command,
                current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                x,
                y,
                it.z,
                mission_type,
            )
        return [Reply(out)]

    def _clear_all(self, msg: mav.MAVLink_message, types: tuple[int, ...]) -> list[Reply]:
        if any(t in self._uploads for t in types):
            return [self._ack(msg, mav.MAV_MISSION_ERROR, msg.mission_type)]
        for t in types:
            self._commit(t, ())
        return [self._ack(msg, mav.MAV_MISSION_ACCEPTED, msg.mission_type)]

    @staticmethod
    def _ack(msg: mav.MAVLink_message, result: int, mission_type: int) -> Reply:
        target = (msg.get_srcSystem(), msg.get_srcComponent())
        return Reply(mav.MAVLink_mission_ack_message(*target, result, mission_type))
