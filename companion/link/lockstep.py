"""The companion's side of the SITL lockstep protocol (contract 7, sitl_bridge/README.md).

The bridge steps its physics to t_k = k·T, sends all telemetry due, then last
`NAMED_VALUE_INT(time_boot_ms = t_k, name = "LS_TICK", value = k)`. The companion sets its
`ManualClock` to t_k, runs one tick, and answers `NAMED_VALUE_INT(t_k, "LS_DONE", k)`. Because
LS_TICK comes after the telemetry of step k, everything read in the tick is current.

Retransmission. While LS_DONE k is awaited the bridge sends LS_TICK k again every retry
interval (a lost LS_TICK, or a lost LS_DONE). The companion runs each tick once: an LS_TICK for
the tick it has already run is answered by sending LS_DONE k again, without running anything
(idempotent); an LS_TICK older than that is a stale copy and is ignored.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from companion.clock import ManualClock

__all__ = ["LS_DONE", "LS_TICK", "LockstepClient", "Tick", "send_done", "tick_of"]

log = logging.getLogger(__name__)

LS_TICK = "LS_TICK"
LS_DONE = "LS_DONE"


@dataclass(frozen=True)
class Tick:
    k: int
    t_s: float


def _name(msg: Any) -> str:
    name = msg.name
    if isinstance(name, bytes):
        name = name.decode("ascii", errors="replace")
    return str(name).rstrip("\x00")


def tick_of(msg: Any) -> Tick | None:
    """The tick an LS_TICK message announces, or None for any other message."""
    if msg.get_type() != "NAMED_VALUE_INT" or _name(msg) != LS_TICK:
        return None
    return Tick(int(msg.value), msg.time_boot_ms / 1000.0)


class LockstepClient:
    """Keeps the companion's clock on the bridge's ticks; runs each tick once."""

    def __init__(self, clock: ManualClock) -> None:
        self._clock = clock
        self.last_tick: Tick | None = None  # the newest tick taken (run, or running)
        self._answered: Tick | None = None  # the newest tick whose LS_DONE was sent
        self._repeat = False  # an LS_TICK for `_answered` came again since it was answered
        self.ticks_skipped = 0  # ticks the bridge stepped that this companion never ran
        self.repeats_answered = 0  # LS_DONE sent again for a retransmitted LS_TICK

    def take(self, messages: Iterable[Any]) -> Tick | None:
        """The newest LS_TICK among `messages` not run yet (the clock set to it), or None.

        A copy of the tick already run marks a repeat, answered by `answer_repeat`."""
        newest: Tick | None = None
        for msg in messages:
            tick = tick_of(msg)
            if tick is None:
                continue
            if self.last_tick is not None and tick.k <= self.last_tick.k:
                self._repeat = self._repeat or tick.k == self.last_tick.k
                continue
            if newest is None or tick.k > newest.k:
                newest = tick
        if newest is None:
            return None
        if self.last_tick is not None and newest.k != self.last_tick.k + 1:
            # The bridge ran on without us (no answer within its lockstep timeout).
            self.ticks_skipped += max(0, newest.k - self.last_tick.k - 1)
            log.debug("lockstep: tick %d after %d", newest.k, self.last_tick.k)
        if newest.t_s >= self._clock.now_s():
            self._clock.set(newest.t_s)
        self.last_tick = newest
        self._repeat = False  # LS_DONE of the new tick answers for the older ones
        return newest

    def done(self, mav: Any, tick: Tick) -> None:
        """Answer LS_DONE for `tick` once the tick's work (and every serial ACK) is complete."""
        self._answered = tick
        self._repeat = False
        send_done(mav, tick)

    def answer_repeat(self, mav: Any) -> bool:
        """Send LS_DONE again if the bridge has repeated the LS_TICK already answered (its
        LS_DONE was lost, or crossed the repeat). True when it did."""
        if not self._repeat or self._answered is None:
            return False
        if self.last_tick is not None and self._answered.k != self.last_tick.k:
            return False  # the tick taken is still running: its own LS_DONE will answer
        self._repeat = False
        self.repeats_answered += 1
        send_done(mav, self._answered)
        return True


def send_done(mav: Any, tick: Tick) -> None:
    """The LS_DONE message for `tick` (time_boot_ms = t_k, value = k)."""
    mav.named_value_int_send(round(tick.t_s * 1000.0), LS_DONE.encode("ascii"), tick.k)
