"""MAVLink endpoints of the bridge and routing between them, as ArduPilot's MAVLink_routing does.

A `Link` wraps one pymavlink connection (udpin:, udpout:, tcp:, tcpin: URLs) speaking MAVLink 2
as system 1 component 1, with its own telemetry schedule. The `Router` learns which link each
(system, component) was heard on and forwards: messages without a target, or with a broadcast
target, go to every other link; targeted messages go to the link their target was heard on;
messages for the autopilot itself (1, 1) are not forwarded. Forwarded packets keep their
original bytes (source ids and sequence numbers).

Several frames may share one UDP datagram: MAVLink parsers read a datagram byte by byte
(pymavlink, MAVSDK's receiver, the MAVLink C library), and ArduPilot's own UDP ports send their
write buffer cut on frame boundaries (AP_HAL utility/packetise). Inside `Link.batch()` the
frames the link sends are held and go out at the end, in order, as few datagrams as fit
`DATAGRAM_MAX_BYTES`: one tick's telemetry and its LS_TICK are one system call, not a dozen.
"""

from __future__ import annotations

import logging
import os
from types import TracebackType

os.environ.setdefault("MAVLINK20", "1")  # before mavutil is imported (SPEC §13)

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from companion.link.frames import read_frames
from sitl_bridge.mavlink.signing import LinkGuard
from sitl_bridge.mavlink.streams import Scheduler

__all__ = [
    "AUTOPILOT_COMPONENT",
    "AUTOPILOT_SYSTEM",
    "DATAGRAM_MAX_BYTES",
    "Link",
    "LinkError",
    "Router",
    "datagrams",
]

log = logging.getLogger(__name__)

AUTOPILOT_SYSTEM = 1
AUTOPILOT_COMPONENT = mav.MAV_COMP_ID_AUTOPILOT1
_SCHEMES = ("udpin:", "udpout:", "tcp:", "tcpin:")
# The largest batch of frames sent as one datagram: an Ethernet MTU (1500 bytes) less the IPv4
# and UDP headers (20 + 8), so a batch crosses a real network unfragmented.
DATAGRAM_MAX_BYTES = 1472


class LinkError(ValueError):
    """An endpoint URL the bridge cannot open."""


class _FrameHold:
    """Stands in for the connection as pymavlink's output file during a batch: pymavlink
    still packs, numbers and signs each frame; only the write is held."""

    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, buf: bytes | bytearray) -> None:
        self.frames.append(bytes(buf))


class _Batch:
    """`Link.batch()`: a context manager as a class, not a generator (it runs several times
    a tick)."""

    def __init__(self, link: Link) -> None:
        self._link = link
        self._outer = False

    def __enter__(self) -> None:
        link = self._link
        self._outer = link._hold is None
        if self._outer:
            hold = _FrameHold()
            mav_out = link._conn.mav
            self._own_file = mav_out.file
            link._hold, mav_out.file = hold, hold

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self._outer:
            return  # a nested batch joins the outer one
        link = self._link
        hold = link._hold
        link._hold, link._conn.mav.file = None, self._own_file
        if hold is not None:
            for datagram in datagrams(hold.frames):
                link._write(datagram)


def datagrams(frames: list[bytes], max_bytes: int = DATAGRAM_MAX_BYTES) -> list[bytes]:
    """Whole frames, in order, joined into as few datagrams of at most `max_bytes` as fit
    (a frame longer than that alone goes as its own datagram)."""
    out: list[bytes] = []
    current: list[bytes] = []
    size = 0
    for frame in frames:
        if current and size + len(frame) > max_bytes:
            out.append(b"".join(current))
            current, size = [], 0
        current.append(frame)
        size += len(frame)
    if current:
        out.append(b"".join(current))
    return out


class Link:
    def __init__(self, name: str, url: str, scheduler: Scheduler) -> None:
        if not url.startswith(_SCHEMES):
            raise LinkError(f"{name} link {url!r}: use one of {', '.join(_SCHEMES)}HOST:PORT")
        self.name = name
        self.url = url
        self.scheduler = scheduler
        try:
            self._conn = mavutil.mavlink_connection(
                url,
                source_system=AUTOPILOT_SYSTEM,
                source_component=AUTOPILOT_COMPONENT,
                dialect="ardupilotmega",
                autoreconnect=True,
            )
        except OSError as exc:
            raise LinkError(f"{name} link {url!r}: {exc.strerror or exc}") from exc
        self._conn.mav.robust_parsing = True
        # UDP: one read per datagram, every frame in it parsed at once (`receive`).
        self._datagrams = isinstance(self._conn, mavutil.mavudp)
        self.received = 0
        self.bad_data = 0  # frames that failed framing, CRC or signature
        self.guard: LinkGuard | None = None
        self._hold: _FrameHold | None = None
        self.datagrams_sent = 0
        self._port: object = None  # the socket `fileno` last saw, and its descriptor
        self._fd: int | None = None

    def guard_with(self, guard: LinkGuard) -> None:
        """Sign and check this link's traffic, and apply the GCS allow-list (signing.py)."""
        self.guard = guard
        guard.attach(self.name, self._conn)

    def fileno(self) -> int | None:
        port = getattr(self._conn, "port", None)
        if port is self._port:
            return self._fd  # asked several times a tick: the socket changes only on reconnect
        try:
            fd = int(port.fileno()) if port is not None else None
        except (OSError, ValueError):
            return None
        self._port, self._fd = port, fd
        return fd

    def refresh_signing(self) -> None:
        """Move the outgoing signing timestamp on with time (signing.py), if this link signs."""
        if self.guard is not None:
            self.guard.refresh()

    def receive(self) -> list[mav.MAVLink_message]:
        """Every message waiting (non-blocking); bad packets are dropped and counted."""
        out: list[mav.MAVLink_message] = []
        self.refresh_signing()
        for msg in self._frames() if self._datagrams else self._messages():
            kind = msg.get_type()
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN_"):
                # pymavlink returns ids outside the dialect without checking their CRC (it
                # has no CRC_EXTRA for them); the MAVLink C library ArduPilot uses fails them.
                self.bad_data += 1
                continue
            if self.guard is not None:
                admitted, replies = self.guard.admit(self.name, msg)
                for reply in replies:
                    self.send(reply)
                if not admitted:
                    continue
            self.received += 1
            out.append(msg)
        return out

    def _frames(self) -> list[mav.MAVLink_message]:
        """The frames of the datagrams waiting, parsed a datagram at a time. pymavlink's
        per-message bookkeeping (`post_message`: message copies by type, loss counters) is
        skipped: nothing here reads it, and the one part of it the wire could need, learning
        a signing link id from a vehicle's heartbeat, never applies to the autopilot's side."""
        frames, error = read_frames(self._conn)  # mavudp.recv: also learns a udpin peer
        if error is not None:
            log.debug("%s link receive: %s", self.name, error)
        return frames

    def _messages(self) -> list[mav.MAVLink_message]:
        """A stream link's messages, through pymavlink's own reader (TCP reconnects)."""
        out: list[mav.MAVLink_message] = []
        while True:
            try:
                msg = self._conn.recv_msg()
            except OSError as exc:  # ConnectionError is an OSError
                log.debug("%s link receive: %s", self.name, exc)
                break
            if msg is None:
                break
            out.append(msg)
        return out

    def send(self, msg: mav.MAVLink_message) -> None:
        """Send as the autopilot (system 1, component 1)."""
        try:
            self._conn.mav.send(msg)
        except OSError as exc:
            log.debug("%s link send: %s", self.name, exc)
        else:
            if self._hold is None:
                self.datagrams_sent += 1

    def forward(self, msg: mav.MAVLink_message) -> None:
        """Send another node's packet unchanged."""
        if self._hold is not None:
            self._hold.frames.append(bytes(msg.get_msgbuf()))
            return
        self._write(bytes(msg.get_msgbuf()))

    def batch(self) -> _Batch:
        """Hold what is sent and forwarded inside, then send it in order, in as few datagrams
        as fit (module doc). Nested batches join the outer one."""
        return _Batch(self)

    def flush(self) -> None:
        """Inside a batch: send what it holds now, in order; it goes on holding what follows."""
        hold = self._hold
        if hold is not None and hold.frames:
            frames, hold.frames = hold.frames, []
            for datagram in datagrams(frames):
                self._write(datagram)

    def _write(self, data: bytes) -> None:
        try:
            self._conn.write(data)
        except OSError as exc:
            log.debug("%s link write: %s", self.name, exc)
        else:
            self.datagrams_sent += 1

    def close(self) -> None:
        self._conn.close()


def target_of(msg: mav.MAVLink_message) -> tuple[int, int] | None:
    """(target_system, target_component) of a message, None if it has no target."""
    system = getattr(msg, "target_system", None)
    if system is None:
        return None
    return int(system), int(getattr(msg, "target_component", 0))


class Router:
    def __init__(self, links: list[Link]) -> None:
        self.links = links
        self._routes: dict[tuple[int, int], Link] = {}

    def learn(self, msg: mav.MAVLink_message, link: Link) -> None:
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if source[0] == AUTOPILOT_SYSTEM and source[1] == AUTOPILOT_COMPONENT:
            return  # our own packets echoed back
        if self._routes.get(source) is not link:
            log.info("route to %d/%d via %s link", source[0], source[1], link.name)
        self._routes[source] = link

    def link_for(self, system: int, component: int) -> Link | None:
        return self._routes.get((system, component))

    def is_for_autopilot(self, msg: mav.MAVLink_message) -> bool:
        target = target_of(msg)
        if target is None:
            return True  # broadcast (HEARTBEAT, RC override without target, ...)
        system, component = target
        return system in (0, AUTOPILOT_SYSTEM) and component in (0, AUTOPILOT_COMPONENT)

    def forward(self, msg: mav.MAVLink_message, came_from: Link) -> None:
        target = target_of(msg)
        if target is None or target[0] == 0 or (target[0] == AUTOPILOT_SYSTEM and target[1] == 0):
            for link in self.links:
                if link is not came_from:
                    link.forward(msg)
            return
        if target == (AUTOPILOT_SYSTEM, AUTOPILOT_COMPONENT):
            return
        route = self._routes.get(target)
        if route is None:
            # ArduPilot also forwards to every link a message for a system it knows of but a
            # component it has not heard yet; a wholly unknown target is dropped.
            known = {link for (s, _), link in self._routes.items() if s == target[0]}
            for link in known:
                if link is not came_from:
                    link.forward(msg)
            return
        if route is not came_from:
            route.forward(msg)

    def send_reply(self, msg: mav.MAVLink_message, fallback: Link | None = None) -> None:
        """Send one of the autopilot's messages to its target, or everywhere if it has none."""
        target = target_of(msg)
        link = self._routes.get(target) if target is not None else None
        if link is not None:
            link.send(msg)
        elif fallback is not None:
            fallback.send(msg)
        else:
            for each in self.links:
                each.send(msg)
