"""Stopping a simulator process as a user does: SIGINT (Ctrl-C), then SIGKILL after a grace.

The bridge, the companion and the drone's harness shut down cleanly on SIGINT (ports closed,
logs flushed, a signing key's timestamp saved); a process that has not ended within the grace
is killed, so no test or tool leaves one behind.
"""

from __future__ import annotations

import signal
import subprocess
from typing import Any

__all__ = ["interrupt"]


def interrupt(process: subprocess.Popen[Any], grace_s: float = 10.0) -> int:
    """SIGINT `process` unless it has ended, kill it after `grace_s`; its exit status."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()
