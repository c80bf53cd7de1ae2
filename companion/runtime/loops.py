"""The two ways to pace `Runtime`: on the clock (the rover), or on the SITL bridge's ticks.

`run_realtime` paces the loop on the clock (`MonotonicClock` on the rover) and counts overruns;
`run_lockstep` runs one tick per LS_TICK from the SITL bridge and answers LS_DONE (contract 7,
`sitl_bridge/README.md`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from companion.clock import ManualClock
from companion.link.lockstep import LockstepClient
from companion.runtime.app import Runtime

__all__ = ["run_lockstep", "run_realtime"]

log = logging.getLogger(__name__)

# Messages kept between ticks before giving up on lockstep and handling them: a tick brings
# a few dozen; this bounds the memory of a companion started with --lockstep on a bridge
# that does not tick.
INBOX_LIMIT = 10_000


def run_realtime(runtime: Runtime, should_stop: Callable[[], bool]) -> None:
    """Tick on the grid k·T of the clock; a tick that outlasts its period skips the missed
    ticks (counted in `runtime.overruns`) rather than running them late in a burst."""
    clock = runtime.clock
    period_s = 1.0 / runtime.runtime_params.loop.control_rate_hz
    next_s = clock.now_s()
    while not should_stop():
        runtime.tick()
        next_s += period_s
        now_s = clock.now_s()
        if now_s > next_s:
            runtime.overruns += 1
            missed = math.ceil((now_s - next_s) / period_s)
            next_s += missed * period_s  # back on the grid, skipping the missed ticks
            log.debug("overrun at tick %d (%d missed)", runtime.ticks, missed)
        clock.sleep_until(next_s)


def run_lockstep(
    runtime: Runtime, should_stop: Callable[[], bool], wait_s: float = 0.1
) -> LockstepClient:
    """One tick per LS_TICK; between ticks, only read the link (wall-clock waits only).

    Determinism: a run must depend on the seed and simulated time alone, not on when the
    host happened to schedule either process. So nothing is handled or sent between ticks.
    Messages read while waiting are kept and handled at the start of the next tick, at its
    time t_k (the bridge sends everything of step k, and its answers to what this companion
    sent in tick k-1, before LS_TICK k); the link's own periodic traffic (heartbeat, stream
    requests) goes out inside the tick; and every message this companion sends in tick k
    precedes its LS_DONE k, so the bridge has handled all of it before it steps to k+1. What
    nothing on the wire waits for (`Runtime.after_answer`: the run-log row) comes after
    LS_DONE k, in the bridge's step. A retransmitted LS_TICK of the tick already run is
    answered again, not run again.

    Returns the lockstep client, whose counters tell how the run went."""
    if not isinstance(runtime.clock, ManualClock):
        raise ValueError("lockstep needs a ManualClock")
    client = LockstepClient(runtime.clock)
    link = runtime.link
    inbox: list[Any] = []
    while not should_stop():
        messages = link.poll()
        inbox.extend(messages)
        tick = client.take(messages)
        if tick is None:
            client.answer_repeat(link.mav)
            if len(inbox) > INBOX_LIMIT:
                # No LS_TICK for thousands of messages: not a lockstep bridge. Serve the GCS
                # anyway rather than hold its traffic without bound.
                runtime.dispatch(inbox)
                inbox = []
            link.wait_readable(wait_s)
            continue
        inbox.extend(link.poll())  # at t_k: heartbeat and stream requests due now, in the tick
        runtime.dispatch(inbox)
        inbox = []
        runtime.control()
        client.done(link.mav, tick)
        runtime.after_answer()  # the run-log row, while the bridge steps
    return client
