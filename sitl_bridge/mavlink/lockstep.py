"""The lockstep rule on the companion link (sitl_bridge/README.md, "Lockstep").

The bridge sends NAMED_VALUE_INT "LS_TICK" (value k, time_boot_ms t_k) after the telemetry of
tick k; the companion answers NAMED_VALUE_INT "LS_DONE" with the same k when its control tick
is done. The bridge steps to t_{k+1} only after LS_DONE k, unless no companion has answered
yet, or LS_DONE is `timeout_s` of wall time late: then it runs at real-time pace until the next
LS_DONE (for the latest tick, or a late one for an older tick: then it waits for the latest).

Retransmission: UDP may lose either message. While LS_DONE k is awaited, LS_TICK k is sent
again every `retry_s` of wall time (`resend_due`); the companion runs tick k once and answers
each copy with LS_DONE k, so a lost message costs one retry interval, not the timeout. The
timeout, counted from the first LS_TICK k, still declares the companion dead.
This class holds those decisions and nothing else; it does no I/O.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

__all__ = ["LS_DONE", "LS_TICK", "Lockstep", "done_index", "tick_message"]

log = logging.getLogger(__name__)

LS_TICK = "LS_TICK"
LS_DONE = "LS_DONE"


def tick_message(k: int, t_s: float) -> mav.MAVLink_message:
    return mav.MAVLink_named_value_int_message(
        round(t_s * 1000.0) & 0xFFFFFFFF, LS_TICK.encode(), k
    )


def done_index(msg: mav.MAVLink_message) -> int | None:
    """k of an LS_DONE message, None for any other message."""
    if msg.get_type() != "NAMED_VALUE_INT":
        return None
    name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
    return int(msg.value) if name.rstrip("\x00") == LS_DONE else None


def is_lockstep(msg: mav.MAVLink_message) -> bool:
    if msg.get_type() != "NAMED_VALUE_INT":
        return False
    name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
    return name.rstrip("\x00") in (LS_TICK, LS_DONE)


@dataclass
class Lockstep:
    timeout_s: float
    retry_s: float | None = None  # None: no retransmission
    synced: bool = False  # a companion is answering: step as soon as it has
    pending_k: int | None = None  # the tick whose LS_DONE is awaited
    sent_wall_s: float = 0.0  # first LS_TICK of `pending_k`
    resent_wall_s: float = 0.0  # latest LS_TICK of `pending_k`
    late_ticks: int = 0  # how many times the companion missed the timeout
    resends: int = 0  # LS_TICK copies sent

    def sent(self, k: int, wall_s: float) -> None:
        self.pending_k = k
        self.sent_wall_s = self.resent_wall_s = wall_s

    def resend_due(self, wall_s: float) -> bool:
        """True when LS_TICK `pending_k` should go out again now (then call `resent`)."""
        return (
            self.retry_s is not None
            and self.synced
            and self.pending_k is not None
            and wall_s - self.resent_wall_s >= self.retry_s
        )

    def resent(self, wall_s: float) -> None:
        self.resent_wall_s = wall_s
        self.resends += 1

    def wait_s(self, wall_s: float, longest_s: float) -> float:
        """How long the caller may block for input before the next resend or the timeout."""
        if not self.synced or self.pending_k is None:
            return longest_s
        until = self.sent_wall_s + self.timeout_s
        if self.retry_s is not None:
            until = min(until, self.resent_wall_s + self.retry_s)
        return max(0.0, min(longest_s, until - wall_s))

    def done(self, k: int) -> None:
        if self.pending_k is None or k > self.pending_k:
            return  # not a tick this bridge sent
        if k < self.pending_k:
            # An answer to an older tick: the companion is alive but was slower than the
            # real-time pace allowed (a loaded host, a slow start). Back to lockstep: wait
            # for its answer to the tick already sent, rather than racing it for ever.
            if not self.synced:
                log.info("lockstep: late LS_DONE %d, waiting for tick %d", k, self.pending_k)
                self.synced = True
            return
        if not self.synced:
            log.info("lockstep: companion answered tick %d, stepping in lockstep", k)
        self.synced = True
        self.pending_k = None

    def may_step(self, wall_s: float) -> bool:
        """True when the next tick may be stepped now (paced by the caller when not synced)."""
        if not self.synced or self.pending_k is None:
            return True
        if wall_s - self.sent_wall_s > self.timeout_s:
            log.warning(
                "lockstep: no LS_DONE for tick %d in %.2f s, running at real-time pace",
                self.pending_k,
                self.timeout_s,
            )
            self.synced = False
            self.late_ticks += 1
            return True
        return False
