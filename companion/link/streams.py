"""Which messages the companion asks its autopilot for, and how.

The modern way is MAV_CMD_SET_MESSAGE_INTERVAL per message (ArduPilot 3.x on, PX4). Older
ArduPilot answers it with MAV_RESULT_UNSUPPORTED, or not at all; then the companion falls back
to REQUEST_DATA_STREAM, ArduPilot's stream groups (the same groups the SRx_ parameters set).
PX4 never needs the fallback. A request that is neither accepted nor refused within the ACK
timeout is re-sent a bounded number of times.

What is asked for follows the state source (`stream_plan`): each tick-rate stream goes to
the one consumer that reads it every tick, the rest come at the status rate, and what the
autopilot streams by default but nothing here reads (RAW_IMU, LOCAL_POSITION_NED, and
HIGHRES_IMU without the companion's EKF) is turned off on this link (interval -1, as
ArduPilot's and PX4's SET_MESSAGE_INTERVAL take it: per link, so a ground station on its own
link keeps its rates).
A refused "off" is only logged: it costs bandwidth, not function, so it is no reason for the
REQUEST_DATA_STREAM fallback.

`StreamRequester` is a small state machine driven by the link: it says what to send and reads
COMMAND_ACKs; it owns no socket and reads no clock.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from companion.link.modes import Flavour

__all__ = [
    "STATE_SOURCES",
    "DataStream",
    "StreamPlan",
    "StreamRequest",
    "StreamRequester",
    "stream_plan",
]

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
MSG_RAW_IMU = 27  # ArduPilot's RAW_SENSORS group: read by nothing here
MSG_LOCAL_POSITION_NED = 32  # ArduPilot's POSITION group beside GLOBAL_POSITION_INT: unread
MSG_SIM_STATE = 108  # SITL's true state: the `truth` state source
STATE_SOURCES = ("autopilot", "ekf", "truth")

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
    position_rate_hz: float,
    attitude_rate_hz: float,
    status_rate_hz: float,
    gps_rate_hz: float,
    state_source: str = "ekf",
) -> StreamPlan:
    """The messages and rates the runtime needs with `state_source` (GPS at its receiver's
    rate: every fix counts).

    Every tick: the `autopilot` source reads GLOBAL_POSITION_INT and ATTITUDE
    (`runtime.nav`), `ekf` ATTITUDE and HIGHRES_IMU (`runtime.ekf_source`), `truth` SIM_STATE.
    GLOBAL_POSITION_INT otherwise only stands in for HOME_POSITION as the reference until
    that arrives, and ATTITUDE under `truth` is read by nothing: both at the status rate."""
    if state_source not in STATE_SOURCES:
        raise ValueError(f"state source {state_source!r} not one of {STATE_SOURCES}")
    slow_hz = status_rate_hz
    position_hz = position_rate_hz if state_source == "autopilot" else slow_hz
    attitude_hz = slow_hz if state_source == "truth" else attitude_rate_hz
    imu_hz = attitude_rate_hz if state_source == "ekf" else 0.0
    requests = [
        StreamRequest(MSG_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT", position_hz),
        StreamRequest(MSG_ATTITUDE, "ATTITUDE", attitude_hz),
        StreamRequest(MSG_HIGHRES_IMU, "HIGHRES_IMU", imu_hz),
        StreamRequest(MSG_RAW_IMU, "RAW_IMU", 0.0),
        StreamRequest(MSG_LOCAL_POSITION_NED, "LOCAL_POSITION_NED", 0.0),
    ]
    if state_source == "truth":
        requests.append(StreamRequest(MSG_SIM_STATE, "SIM_STATE", attitude_rate_hz))
    requests += [
        StreamRequest(MSG_GPS_RAW_INT, "GPS_RAW_INT", gps_rate_hz),
        StreamRequest(MSG_SYS_STATUS, "SYS_STATUS", status_rate_hz),
        StreamRequest(MSG_MISSION_CURRENT, "MISSION_CURRENT", status_rate_hz),
        StreamRequest(MSG_HOME_POSITION, "HOME_POSITION", min(status_rate_hz, 1.0)),
        StreamRequest(MSG_POSITION_TARGET_GLOBAL_INT, "POSITION_TARGET_GLOBAL_INT", status_rate_hz),
    ]
    # ArduPilot's groups are coarser: EXTRA1 holds ATTITUDE and, in SITL, SIM_STATE.
    fallback = (
        DataStream(MAV_DATA_STREAM_POSITION, max(1, round(position_hz))),
        DataStream(MAV_DATA_STREAM_EXTRA1, max(1, round(attitude_rate_hz))),
        DataStream(MAV_DATA_STREAM_EXTENDED_STATUS, max(1, round(status_rate_hz))),
    )
    return StreamPlan(tuple(requests), fallback)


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
        if pending.request.rate_hz <= 0.0:
            return []  # a message it does not send, or will not stop: nothing to fall back for
        if flavour is Flavour.PX4 or self.fallback_used:
            return []
        self.fallback_used = True
        return list(self._plan.fallback)

    @property
    def settled(self) -> bool:
        return not self._pending and not self._unsent
