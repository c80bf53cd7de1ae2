"""Which messages the companion asks its autopilot for, and how.

The modern way is MAV_CMD_SET_MESSAGE_INTERVAL per message (ArduPilot 3.x on, PX4). Older
ArduPilot answers it with MAV_RESULT_UNSUPPORTED, or not at all; then the companion falls back
to REQUEST_DATA_STREAM, ArduPilot's stream groups (the same groups the SRx_ parameters set).
PX4 never needs the fallback. A request that is neither accepted nor refused within the ACK
timeout is re-sent a bounded number of times.

`StreamRequester` is a small state machine driven by the link: it says what to send and reads
COMMAND_ACKs; it owns no socket and reads no clock.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from companion.link.modes import Flavour

__all__ = ["DataStream", "StreamPlan", "StreamRequest", "StreamRequester"]

log = logging.getLogger(__name__)

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_UNSUPPORTED = 3


@dataclass(frozen=True)
class StreamRequest:
    message_id: int
    name: str
    rate_hz: float


@dataclass(frozen=True)
class DataStream:
    """A REQUEST_DATA_STREAM group (MAV_DATA_STREAM_*) at a rate."""

    stream_id: int
    rate_hz: int


# MAVLink message ids of what the runtime reads.
MSG_GLOBAL_POSITION_INT = 33
MSG_ATTITUDE = 30
MSG_GPS_RAW_INT = 24
MSG_SYS_STATUS = 1
MSG_MISSION_CURRENT = 42
MSG_HOME_POSITION = 242
MSG_POSITION_TARGET_GLOBAL_INT = 87  # the GUIDED / reposition target
MSG_HIGHRES_IMU = 105  # the companion's own EKF predicts on it

# ArduPilot's stream groups holding those messages (GCS_Common.cpp, ap_message lists):
# EXTENDED_STATUS 2 (SYS_STATUS, GPS_RAW_INT, MISSION_CURRENT), POSITION 6
# (GLOBAL_POSITION_INT), EXTRA1 10 (ATTITUDE).
MAV_DATA_STREAM_EXTENDED_STATUS = 2
MAV_DATA_STREAM_POSITION = 6
MAV_DATA_STREAM_EXTRA1 = 10


@dataclass(frozen=True)
class StreamPlan:
    requests: tuple[StreamRequest, ...]
    fallback: tuple[DataStream, ...]


def stream_plan(
    position_rate_hz: float, attitude_rate_hz: float, status_rate_hz: float, gps_rate_hz: float
) -> StreamPlan:
    """The messages and rates the runtime needs (GPS at its receiver's rate: every fix counts)."""
    requests = (
        StreamRequest(MSG_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT", position_rate_hz),
        StreamRequest(MSG_ATTITUDE, "ATTITUDE", attitude_rate_hz),
        StreamRequest(MSG_HIGHRES_IMU, "HIGHRES_IMU", attitude_rate_hz),
        StreamRequest(MSG_GPS_RAW_INT, "GPS_RAW_INT", gps_rate_hz),
        StreamRequest(MSG_SYS_STATUS, "SYS_STATUS", status_rate_hz),
        StreamRequest(MSG_MISSION_CURRENT, "MISSION_CURRENT", status_rate_hz),
        StreamRequest(MSG_HOME_POSITION, "HOME_POSITION", min(status_rate_hz, 1.0)),
        StreamRequest(MSG_POSITION_TARGET_GLOBAL_INT, "POSITION_TARGET_GLOBAL_INT", status_rate_hz),
    )
    fallback = (
        DataStream(MAV_DATA_STREAM_POSITION, max(1, round(position_rate_hz))),
        DataStream(MAV_DATA_STREAM_EXTRA1, max(1, round(attitude_rate_hz))),
        DataStream(MAV_DATA_STREAM_EXTENDED_STATUS, max(1, round(status_rate_hz))),
    )
    return StreamPlan(requests, fallback)


def interval_us(rate_hz: float) -> int:
    """SET_MESSAGE_INTERVAL's param2: µs between messages; -1 disables a message."""
    return -1 if rate_hz <= 0.0 else round(1e6 / rate_hz)


@dataclass
class _Pending:
    request: StreamRequest
    sent_t_s: float
    attempts: int


class StreamRequester:
    """Drives the stream requests after the autopilot is (re)found."""

    def __init__(self, plan: StreamPlan, ack_timeout_s: float, max_attempts: int) -> None:
        self._plan = plan
        self._ack_timeout_s = ack_timeout_s
        self._max_attempts = max_attempts
        self._pending: dict[int, _Pending] = {}
        self._unsent: list[StreamRequest] = []
        self.fallback_used = False
        self.accepted: set[int] = set()

    def restart(self) -> None:
        """Ask for everything again (a new or reconnected autopilot)."""
        self._pending.clear()
        self._unsent = list(self._plan.requests)
        self.accepted.clear()
        self.fallback_used = False

    def due(self, now_s: float) -> tuple[list[StreamRequest], list[DataStream]]:
        """SET_MESSAGE_INTERVAL requests and REQUEST_DATA_STREAM groups to send now."""
        out: list[StreamRequest] = []
        fallback = False
        for req in self._unsent:
            self._pending[req.message_id] = _Pending(req, now_s, 1)
            out.append(req)
        self._unsent = []
        for msg_id, pending in list(self._pending.items()):
            if now_s - pending.sent_t_s < self._ack_timeout_s:
                continue
            if pending.attempts >= self._max_attempts:
                log.warning(
                    "no answer to SET_MESSAGE_INTERVAL for %s after %d tries",
                    pending.request.name,
                    pending.attempts,
                )
                del self._pending[msg_id]
                fallback = True
                continue
            pending.attempts += 1
            pending.sent_t_s = now_s
            out.append(pending.request)
        groups: list[DataStream] = []
        if fallback and not self.fallback_used:
            groups = list(self._plan.fallback)
            self.fallback_used = True
        return out, groups

    def on_ack(self, command: int, result: int, flavour: Flavour) -> list[DataStream]:
        """Read a COMMAND_ACK; returns the fallback groups if the autopilot refused the command."""
        if command != MAV_CMD_SET_MESSAGE_INTERVAL or not self._pending:
            return []
        # ACKs carry no message id: they answer the requests in the order they were sent.
        msg_id, pending = next(iter(self._pending.items()))
        del self._pending[msg_id]
        if result == MAV_RESULT_ACCEPTED:
            self.accepted.add(msg_id)
            return []
        log.info("autopilot refused SET_MESSAGE_INTERVAL for %s (%d)", pending.request.name, result)
        if flavour is Flavour.PX4 or self.fallback_used:
            return []
        self.fallback_used = True
        return list(self._plan.fallback)

    @property
    def settled(self) -> bool:
        return not self._pending and not self._unsent
