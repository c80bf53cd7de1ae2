"""Reading a pymavlink connection a datagram (or a serial burst) at a time, each parsed whole.

`recv_match` reads and dispatches one message per call; a SITL tick, or a radio's aggregated
packet, brings dozens in one datagram. Both ends of the project's MAVLink links read this way.
"""

from __future__ import annotations

from typing import Any

__all__ = ["read_frames"]


def read_frames(conn: Any, chunk_bytes: int | None = None) -> tuple[list[Any], Exception | None]:
    """The frames of everything waiting on `conn` (a pymavlink connection), and the read error
    that ended the reading, if one did. `chunk_bytes`: the most one read takes (None: the
    connection's own, a whole datagram on UDP).

    pymavlink's `post_message` bookkeeping (message copies by type, loss counters, flight-mode
    strings) is skipped: the callers keep their own state."""
    frames: list[Any] = []
    while True:
        try:
            data = conn.recv() if chunk_bytes is None else conn.recv(chunk_bytes)
            if not data:
                return frames, None
            if conn.first_byte:
                conn.auto_mavlink_version(data)
            parsed = conn.mav.parse_buffer(data)
        except (OSError, ValueError) as exc:  # a socket gone; ConnectionError is an OSError
            return frames, exc
        if parsed:
            frames.extend(parsed)
