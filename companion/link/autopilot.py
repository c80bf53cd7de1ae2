"""The companion's MAVLink connection to its autopilot, over pymavlink.

The companion is component 191 (MAV_COMP_ID_ONBOARD_COMPUTER) on the autopilot's system id and
sends ONBOARD_CONTROLLER heartbeats, so ArduPilot and PX4 route GCS traffic for component 191
(parameters) to it. On the first heartbeat from component 1 it learns the flavour and asks for
its streams (`streams`); after `autopilot_timeout_s` without one it calls the link lost, and a
serial or TCP client connection is closed and reopened every `reconnect_interval_s`.

Every message in and out is written to a tlog (8-byte big-endian µs timestamp on the injected
clock, then the MAVLink frame: the format MAVProxy and `mavlogdump.py` read).

With `enable_signing(key)` the link is MAVLink 2 signed both ways: every message out carries a
signature, and unsigned, wrong-key and replayed messages in are dropped (no allow-unsigned
callback, as ArduPilot with a key set) and counted. The outgoing timestamp starts at the later
of pymavlink's wall-time value and the key file's saved one, and advances at least with the
injected clock, so it never goes backwards across restarts (`signing_timestamp_10us` to save).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import select
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from companion.clock import Clock
from companion.link.frames import read_frames
from companion.link.modes import Flavour, Mode, custom_mode_for
from companion.link.streams import (
    MAV_CMD_SET_MESSAGE_INTERVAL,
    StreamRequester,
    interval_us,
    stream_plan,
)
from companion.link.telemetry import Telemetry, decoded_fields
from companion.runtime.params import LinkParams
from companion.security import SigningKey

# pymavlink picks MAVLink 2 framing only if MAVLINK20 is set before it is imported.
os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

__all__ = ["AutopilotLink", "LinkError", "LinkStatus", "open_connection"]

log = logging.getLogger(__name__)

COMPANION_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
AUTOPILOT_COMPONENT = 1  # MAV_COMP_ID_AUTOPILOT1
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_CMD_DO_SET_MODE = 176
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
# Bytes asked of a stream link per read (a datagram link returns one datagram whatever it is
# asked): a tick's telemetry at 921600 baud is well under this.
READ_CHUNK_BYTES = 4096


class LinkError(RuntimeError):
    """The autopilot connection cannot be opened or used."""


@dataclass(frozen=True)
class LinkStatus:
    connected: bool
    flavour: Flavour | None
    reconnects: int
    streams_fallback: bool


def open_connection(url: str, baud: int, sysid: int) -> Any:
    """A pymavlink connection for `url`: udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial device.

    A serial device is `/dev/ttyAMA0` (baud from `baud`) or `/dev/ttyAMA0:921600`.
    """
    device = url
    if url.startswith("serial:"):
        device = url[len("serial:") :]
    if device.startswith("/dev/") and ":" in device:
        device, _, rate = device.rpartition(":")
        baud = int(rate)
    try:
        return mavutil.mavlink_connection(
            device,
            baud=baud,
            source_system=sysid,
            source_component=COMPANION_COMPONENT,
            dialect="ardupilotmega",
            autoreconnect=False,
        )
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open autopilot link {url!r}: {exc}") from exc


class _Tlog:
    def __init__(self, path: Path, clock: Clock) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] = path.open("wb")
        self._clock = clock

    def write(self, msg: Any) -> None:
        usec = round(self._clock.now_s() * 1e6)
        self._file.write(struct.pack(">Q", usec))
        self._file.write(msg.get_msgbuf())

    def close(self) -> None:
        self._file.close()


class AutopilotLink:
    """Owns the connection; `poll()` each tick returns the messages that arrived."""

    def __init__(
        self,
        url: str,
        params: LinkParams,
        clock: Clock,
        autopilot_timeout_s: float,
        baud: int = 921600,
        tlog_path: Path | None = None,
        state_source: str = "ekf",
    ) -> None:
        self.url = url
        self.params = params
        self._clock = clock
        self._baud = baud
        self._timeout_s = autopilot_timeout_s
        self._tlog = _Tlog(tlog_path, clock) if tlog_path is not None else None
        self._streams = StreamRequester(
            stream_plan(
                params.position_rate_hz,
                params.attitude_rate_hz,
                params.status_rate_hz,
                params.gps_rate_hz,
                state_source,
            ),
            params.ack_timeout_s,
            params.max_attempts,
        )
        self.telemetry = Telemetry()
        self._pending: dict[str, Any] = {}  # telemetry decoded in this poll, not yet folded in
        self._connected = False
        self._reconnects = 0
        self._next_heartbeat_s = 0.0
        self._next_reconnect_s = 0.0
        self._conn: Any = None
        self._signing_key: SigningKey | None = None
        self._signing_base: tuple[int, float] | None = None  # (timestamp, clock time)
        self.signing_rejected = 0  # unsigned, wrong-key or replayed messages dropped
        self._reopenable = not url.startswith(("udpin:", "udpout:", "tcpin:"))
        self._open()

    # --- connection ---------------------------------------------------------------------------

    def _open(self) -> None:
        self._conn = open_connection(self.url, self._baud, self.params.autopilot_sysid)
        self._conn.target_system = self.params.autopilot_sysid
        self._conn.target_component = AUTOPILOT_COMPONENT
        if self._tlog is not None:
            self._conn.mav.set_send_callback(self._tlog.write)
        if self._signing_key is not None:
            self._apply_signing(self._signing_key)

    def enable_signing(self, key: SigningKey) -> None:
        """Sign every message out; accept only messages signed with `key` (module doc)."""
        self._signing_key = key
        self._apply_signing(key)

    def _apply_signing(self, key: SigningKey) -> None:
        previous = self.signing_timestamp_10us
        self._conn.setup_signing(key.key, sign_outgoing=True, allow_unsigned_callback=None)
        signing = self._conn.mav.signing
        signing.timestamp = max(signing.timestamp, previous, key.timestamp_10us + 1)
        self._signing_base = (signing.timestamp, self._clock.now_s())

    @property
    def signing_timestamp_10us(self) -> int:
        """The latest outgoing signing timestamp (0 unsigned): save it with the key on exit."""
        if self._conn is None or self._signing_key is None:
            return 0
        return int(self._conn.mav.signing.timestamp)

    def signing_counts(self) -> dict[str, int]:
        """Signed messages accepted, bad signatures, and every message rejected (unsigned too:
        pymavlink counts those only with an allow-unsigned callback, so the link does)."""
        s = self._conn.mav.signing
        return {"good": s.goodsig_count, "bad": s.badsig_count, "rejected": self.signing_rejected}

    def _advance_signing(self, now_s: float) -> None:
        # pymavlink adds 1 per message sent; the MAVLink signing rules ask the timestamp to
        # follow time, or receivers call a quiet link's messages stale.
        if self._signing_base is None:
            return
        base_ts, base_s = self._signing_base
        signing = self._conn.mav.signing
        signing.timestamp = max(signing.timestamp, base_ts + int((now_s - base_s) * 100_000))

    def _reopen(self) -> None:
        log.warning("reopening autopilot link %s", self.url)
        with contextlib.suppress(OSError):
            self._conn.close()
        try:
            self._open()
            self._reconnects += 1
        except LinkError as exc:
            log.warning("%s", exc)

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
        if self._tlog is not None:
            self._tlog.close()

    @property
    def mav(self) -> Any:
        """The pymavlink MAVLink encoder: `link.mav.<message>_send(...)`."""
        return self._conn.mav

    def fileno(self) -> int | None:
        fd = getattr(self._conn, "fd", None)
        return int(fd) if fd is not None else None

    def wait_readable(self, timeout_s: float) -> bool:
        """Block until something arrives or `timeout_s` (wall time) passes."""
        fd = self.fileno()
        if fd is None:
            return bool(self._conn.select(timeout_s))
        readable, _, _ = select.select([fd], [], [], timeout_s)
        return bool(readable)

    def status(self) -> LinkStatus:
        flavour = self.telemetry.status.flavour if self.telemetry.status else None
        return LinkStatus(self._connected, flavour, self._reconnects, self._streams.fallback_used)

    @property
    def connected(self) -> bool:
        return self._connected

    @property
    def flavour(self) -> Flavour:
        status = self.telemetry.status
        return status.flavour if status is not None else Flavour.GENERIC

    # --- each tick ----------------------------------------------------------------------------

    def poll(self) -> list[Any]:
        """Read everything waiting (non-blocking), keep telemetry and link state up to date."""
        now_s = self._clock.now_s()
        self._advance_signing(now_s)
        messages: list[Any] = []
        for msg in self._read_frames():
            kind = msg.get_type()
            if kind == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.signing_rejected += 1
                continue
            if self._tlog is not None:
                self._tlog.write(msg)
            self._handle(msg, kind, now_s)
            messages.append(msg)
        self._fold_telemetry()
        self._service(now_s)
        return messages

    def _fold_telemetry(self) -> None:
        """Apply the telemetry decoded since the last fold: once per poll, and before the
        link itself reads `telemetry` mid-poll (a heartbeat's flavour, for an ack)."""
        if self._pending:
            self.telemetry = dataclasses.replace(self.telemetry, **self._pending)
            self._pending = {}

    def _read_frames(self) -> list[Any]:
        """Every frame waiting, parsed: one read per datagram (the SITL bridge sends a tick's
        frames as one) or per serial burst, not one per message as `recv_match` reads.

        pymavlink's `post_message` bookkeeping (per-type message copies, flight-mode strings,
        loss counters) is skipped: this link keeps its own state in `Telemetry`. The one part
        of it the wire needs, a signed link replying with the link id it hears from its
        autopilot (MAVLink signing: link ids are per channel), is kept in `_learn_link_id`."""
        frames, error = read_frames(self._conn, READ_CHUNK_BYTES)
        if error is not None:
            log.warning("autopilot link read failed: %s", error)
        if self._signing_key is not None:
            for msg in frames:
                self._learn_link_id(msg)
        return frames

    def _learn_link_id(self, msg: Any) -> None:
        signing = self._conn.mav.signing
        if (
            signing.link_id == 0
            and msg.get_type() != "BAD_DATA"
            and msg.get_signed()
            and msg.get_link_id() != 0
            and self._from_autopilot(msg)
        ):
            signing.link_id = msg.get_link_id()

    def _from_autopilot(self, msg: Any) -> bool:
        return bool(
            msg.get_srcSystem() == self.params.autopilot_sysid
            and msg.get_srcComponent() == AUTOPILOT_COMPONENT
        )

    def _handle(self, msg: Any, kind: str, now_s: float) -> None:
        if not self._from_autopilot(msg):
            return
        if kind == "HEARTBEAT" and msg.type in (MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER):
            return
        changes = decoded_fields(msg, now_s)
        if changes:
            self._pending.update(changes)
        if kind == "HEARTBEAT" and not self._connected:
            self._fold_telemetry()
            self._connected = True
            log.info("autopilot found: %s, mode %s", self.flavour.value, self.mode_name)
            self._streams.restart()
        elif kind == "COMMAND_ACK":
            self._fold_telemetry()
            for group in self._streams.on_ack(msg.command, msg.result, self.flavour):
                self._request_data_stream(group.stream_id, group.rate_hz)

    def _service(self, now_s: float) -> None:
        if now_s >= self._next_heartbeat_s:
            self.send_heartbeat()
            self._next_heartbeat_s = now_s + 1.0 / self.params.heartbeat_rate_hz
        last = self.telemetry.heartbeat_t_s
        if self._connected and last is not None and now_s - last > self._timeout_s:
            self._connected = False
            log.warning("autopilot link lost: no heartbeat for %.1f s", now_s - last)
            self._next_reconnect_s = now_s + self.params.reconnect_interval_s
        if not self._connected and self._reopenable and now_s >= self._next_reconnect_s:
            if last is not None:
                self._reopen()
            self._next_reconnect_s = now_s + self.params.reconnect_interval_s
        if self._connected:
            requests, groups = self._streams.due(now_s)
            for req in requests:
                self.command_long(
                    MAV_CMD_SET_MESSAGE_INTERVAL, req.message_id, interval_us(req.rate_hz)
                )
            for group in groups:
                self._request_data_stream(group.stream_id, group.rate_hz)

    # --- sending ------------------------------------------------------------------------------

    def send_heartbeat(self) -> None:
        self._conn.mav.heartbeat_send(
            MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE
        )

    def command_long(self, command: int, *params: float) -> None:
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self._conn.mav.command_long_send(
            self.params.autopilot_sysid, AUTOPILOT_COMPONENT, command, 0, *p
        )

    def _request_data_stream(self, stream_id: int, rate_hz: int) -> None:
        log.info("requesting data stream %d at %d Hz (REQUEST_DATA_STREAM)", stream_id, rate_hz)
        self._conn.mav.request_data_stream_send(
            self.params.autopilot_sysid, AUTOPILOT_COMPONENT, stream_id, rate_hz, 1
        )

    def set_mode(self, mode: Mode) -> None:
        """Ask the autopilot for `mode` (MAV_CMD_DO_SET_MODE)."""
        custom = custom_mode_for(self.flavour, mode)
        if self.flavour is Flavour.PX4:
            main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
            self.command_long(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        else:
            self.command_long(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)

    @property
    def mode_name(self) -> str:
        status = self.telemetry.status
        return status.mode.name if status is not None else "UNKNOWN"
