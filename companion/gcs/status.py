"""STATUSTEXT for events, and the key internal signals as NAMED_VALUE_FLOAT / DEBUG_VECT.

STATUSTEXT text is at most 50 characters per message; longer texts are cut into chunks with
the MAVLink 2 `id`/`chunk_seq` fields so a GCS can join them. Only changes are announced:
`Announcer.say_on_change` keeps the last text per topic (mode, manoeuvre, fault, ...).

Signals go at `signal_rate_hz`: NAMED_VALUE_FLOAT names are at most 10 characters; the
commanded velocity goes as one DEBUG_VECT ("CMD_VW": v_x, ω, 0) so plots line up in a tlog.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

__all__ = ["Announcer", "SignalSender"]

log = logging.getLogger(__name__)

STATUSTEXT_LEN = 50
NAMED_VALUE_LEN = 10
MAV_SEVERITY_ERROR = 3
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6


class Announcer:
    """Sends STATUSTEXT (and logs it)."""

    def __init__(self, mav: Any) -> None:
        self._mav = mav
        self._last: dict[str, str] = {}
        self._next_id = 1

    def say(self, severity: int, text: str) -> None:
        level = logging.WARNING if severity <= MAV_SEVERITY_WARNING else logging.INFO
        log.log(level, "STATUSTEXT: %s", text)
        raw = text.encode("ascii", errors="replace")
        chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)] or [b""]
        text_id = 0
        if len(chunks) > 1:
            text_id = self._next_id
            self._next_id = self._next_id % 65535 + 1
        for seq, chunk in enumerate(chunks):
            self._mav.statustext_send(severity, chunk, text_id, seq)

    @property
    def topics(self) -> set[str]:
        """Topics announced so far."""
        return set(self._last)

    def say_on_change(self, topic: str, severity: int, text: str) -> None:
        if self._last.get(topic) != text:
            self._last[topic] = text
            self.say(severity, text)


class SignalSender:
    """Sends named signals at a fixed rate of the injected clock."""

    def __init__(self, mav: Any, rate_hz: float) -> None:
        self._mav = mav
        self._period_s = 1.0 / rate_hz if rate_hz > 0.0 else 0.0
        self._next_s = 0.0

    def due(self, t_s: float) -> bool:
        """Whether the signals are due at t_s: callers build the values and `send` only then."""
        return self._period_s > 0.0 and t_s >= self._next_s

    def send(
        self,
        t_s: float,
        values: Mapping[str, float],
        vectors: Mapping[str, tuple[float, float, float]],
    ) -> None:
        """NAMED_VALUE_FLOAT per value, DEBUG_VECT per vector; the next is due a period on."""
        self._next_s = t_s + self._period_s
        time_boot_ms = round(t_s * 1000.0) & 0xFFFFFFFF
        for name, value in values.items():
            self._mav.named_value_float_send(
                time_boot_ms, name[:NAMED_VALUE_LEN].encode("ascii"), float(value)
            )
        for name, (x, y, z) in vectors.items():
            self._mav.debug_vect_send(
                name[:NAMED_VALUE_LEN].encode("ascii"), round(t_s * 1e6), x, y, z
            )
