"""SIGINT (Ctrl-C) and SIGTERM: how the companion, the simulator and their tools are stopped.

While a program runs, either signal asks it to stop. Once it has stopped, both are ignored until
the process is gone: a supervisor's stop can cross the program's own end (the bridge's
`--duration`, the drone relay's closed control pipe), and a signal that lands while the
interpreter tears down its handlers would otherwise kill the exit with status -2 or print
CPython's "Signal 2 ignored due to race condition" traceback. SIGKILL still ends a process that
hangs in its exit.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["STOP_SIGNALS", "ignore_stop_signals", "stop_on_signals"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def ignore_stop_signals() -> None:
    """The program has stopped: a later SIGINT or SIGTERM has nothing left to stop.

    A signal already pending runs its old handler first (`signal.signal` checks for one)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


@contextmanager
def stop_on_signals(stop: Callable[[], None]) -> Iterator[None]:
    """SIGINT and SIGTERM call `stop` inside the block (it must return quickly: it runs between
    two bytecodes of the main thread); after the block both are ignored."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda _sig, _frame: stop())
    try:
        yield
    finally:
        ignore_stop_signals()
