"""The two ways to pace `Runtime`: on the clock (the rover), or on the SITL bridge's ticks.

`run_realtime` paces the loop on the clock (`MonotonicClock` on the rover) and counts overruns;
`run_lockstep` runs one tick per LS_TICK from the SITL bridge and answers LS_DONE (contract 7,
`sitl_bridge/README.md`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from companion.clock import ManualClock
from companion.link.lockstep import LockstepClient
from companion.runtime.app import Runtime

__all__ = ["run_lockstep", "run_realtime"]

log = logging.getLogger(__name__)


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
    """One tick per LS_TICK; between ticks, serve the link (wall-clock waits only).

    Returns the lockstep client, whose counters tell how the run went."""
    if not isinstance(runtime.clock, ManualClock):
        raise ValueError("lockstep needs a ManualClock")
    client = LockstepClient(runtime.clock)
    while not should_stop():
        messages = runtime.link.poll()
        tick = client.take(messages)
        runtime.dispatch(messages)
        if tick is None:
            runtime.link.wait_readable(wait_s)
            continue
        runtime.control()
        LockstepClient.done(runtime.link.mav, tick)
    return client
